<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS profile: loopback only (the default; every test sets CYCLONEDDS_URI to this file).
     One host, interface lo, no multicast (lo has none): discovery is unicast to 127.0.0.1, which
     needs participant indices (each participant on the host gets its own port pair; up to
     MaxAutoParticipantIndex+1 participants per domain on this host).
     Tuned for large samples (a 100k-voxel scene is 2.8 MB) without slowing the small per-frame
     batches: what each setting does and the figures measured with and without it (ddsperf
     anchor in the same run): docs/dds.md "Cyclone profiles". Cyclone 0.10.2 (Debian 12). -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="lo"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
      <!-- lo's MTU is 64 KiB, so nothing is IP-fragmented up to a 65507-byte UDP payload: send
           64 KB datagrams (default 14720 B) holding 64000-byte DDS fragments (default 1344 B).
           A 2.8 MB scene is 44 datagrams instead of ~200 (and 44 fragments instead of 2084, so
           a lost stretch is repaired in one NACKFRAG, whose bitmap covers 256 fragments), i.e.
           a quarter of the sendmsg/recvmsg calls and receive-thread wake-ups. Measured (ddsperf
           2.8 MB, same run): alone x1.1; with the receive buffer below, 2.7 ms -> 1.3 ms. -->
      <MaxMessageSize>65500B</MaxMessageSize>
      <FragmentSize>64000B</FragmentSize>
      <!-- Retransmits in the same 64 KB datagrams (default 1456 B): a late joiner gets the
           transient-local scene by retransmission, so this is the late joiner's path. -->
      <MaxRexmitMessageSize>65500B</MaxRexmitMessageSize>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>20</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="127.0.0.1"/>
      </Peers>
    </Discovery>
    <Internal>
      <!-- Ask for an 8 MB socket receive buffer, and take what the kernel grants: with "max"
           alone (no "min") Cyclone requests the size and carries on with less when
           net.core.rmem_max caps it (a "min" it cannot get stops the domain), so this profile
           works with the kernel's defaults (CI, a fresh VM) and gains with
           systemd/99-echosight-sockets.conf. A whole 2.8 MB burst then fits even while the
           receive thread is descheduled on a busy machine; with Cyclone's default (1 MB asked)
           the burst overflows, the lost datagrams wait for a heartbeat and a NACK, and a scene
           took ~100 ms. The largest single gain: ddsperf 2.8 MB p50 51 ms -> 1.3 ms. -->
      <SocketReceiveBufferSize max="8MB"/>
      <!-- Not set here: NackDelay 1ms / HeartbeatInterval 5ms (min, minsched 1ms). They repair
           losses quickly when the kernel caps the buffer above at its default 208 KiB (ddsperf
           2.8 MB p50 102 ms -> 7 ms with the buffer capped so), but in the same runs they
           doubled the per-frame batch's p50 (0.06 -> 0.12 ms, ddsperf's alike): the extra
           heartbeat / ACKNACK traffic on every small write. The per-frame stream comes first;
           with the buffer granted there are no losses to repair. docs/dds.md has the figures. -->
      <!-- A late joiner's whole scene in one retransmit burst: Cyclone queues at most
           MaxQueuedRexmitBytes (default 512 KiB) and sends at most BurstSize/MaxRexmit (default
           1 MiB) per NACK, which cuts a 2.8 MB transient-local scene into 3-6 NACK rounds. -->
      <MaxQueuedRexmitBytes>8MB</MaxQueuedRexmitBytes>
      <BurstSize>
        <MaxRexmit>8MB</MaxRexmit>
      </BurstSize>
    </Internal>
  </Domain>
</CycloneDDS>

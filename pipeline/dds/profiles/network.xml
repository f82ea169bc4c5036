<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS profile for the scanning computer and the glasses on a wired or Wi-Fi link.
     Install as /etc/echosight/cyclonedds-network.xml and point CYCLONEDDS_URI at it (the systemd
     unit does). Edit the interface name. Why each setting: docs/dds.md "Cyclone profiles". What
     was measured (on loopback, pipeline/dds/profiles/loopback.xml) and what is reasoned for a real
     link is said at each setting. Cyclone 0.10.2 (Debian 12). -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <!-- The link to the glasses (e.g. wlan0 or eth0); "auto" picks the first usable one. -->
        <NetworkInterface autodetermine="true" priority="default"/>
      </Interfaces>
      <!-- Wi-Fi multicast is sent at the lowest basic rate and is lossy: use it for discovery only. -->
      <AllowMulticast>spdp</AllowMulticast>
      <!-- UDP payload per datagram: 1456 keeps IPv4 + UDP + RTPS headers inside a 1500-byte MTU,
           so no IP fragmentation (one lost IP fragment loses the whole datagram; one lost DDS
           fragment costs one retransmitted fragment). Reasoned: loopback's 64 KB datagrams
           (measured faster there) would be IP-fragmented into ~44 frames on Ethernet/Wi-Fi. -->
      <MaxMessageSize>1456B</MaxMessageSize>
      <FragmentSize>1344B</FragmentSize>
    </General>
    <Internal>
      <!-- A whole scene burst (a 100k-voxel scene is 2.8 MB) fits the receive buffer while the
           receive thread is descheduled: measured on loopback, the buffer is what turned a
           ~100 ms scene into ~1 ms. "min": Cyclone refuses to start when the kernel
           (net.core.rmem_max) grants less, which makes a missing
           systemd/99-echosight-sockets.conf visible at install time instead of as slow scenes. -->
      <SocketReceiveBufferSize min="8MB"/>
      <!-- Room for a scene's datagrams in the kernel while the NIC / Wi-Fi queue drains, so
           sendmsg does not block the publisher's thread per datagram. Reasoned (on loopback the
           send buffer made no measurable difference, the datagrams go straight across). -->
      <SocketSendBufferSize min="2MB"/>
      <!-- Let the writer keep a whole scene unacknowledged in flight before it throttles
           (default 500 kB, adaptive from 30 kB: a scene would stall its writer until acked). -->
      <Watermarks>
        <WhcHigh>4MB</WhcHigh>
      </Watermarks>
      <!-- Repair lost fragments promptly: NACK 10 ms after a heartbeat shows a gap (default
           100 ms); heartbeat every 50 ms while data is unacknowledged (default 100 ms), no
           sooner than 5 ms, and schedule the first one to a newly matched reader (a late
           joiner) 5 ms out (minsched, default 20 ms). Reasoned for a real link: slower than
           loopback's 1 ms / 5 ms so a lossy Wi-Fi link is not flooded with control traffic;
           on loopback these timings took a loss-bound 2.8 MB scene from 102 ms to 7 ms. -->
      <NackDelay>10ms</NackDelay>
      <HeartbeatInterval min="5ms" minsched="5ms" max="100ms">50ms</HeartbeatInterval>
      <!-- A late joiner gets the transient-local scene by retransmission: let one NACK release
           the whole 2.8 MB scene (defaults: 512 KiB queued, 1 MiB per burst, i.e. 3-6 NACK
           rounds of NackDelay + a round trip each). Reasoned: the first transmission of every
           scene is already one unthrottled burst of that size (BurstSize/MaxInitTransmit is
           unlimited by default), so a retransmit burst is no harder on the link. -->
      <MaxQueuedRexmitBytes>4MB</MaxQueuedRexmitBytes>
      <BurstSize>
        <MaxRexmit>4MB</MaxRexmit>
      </BurstSize>
    </Internal>
  </Domain>
</CycloneDDS>

// Issue #24 item 5: the OpenIGTLink server, tested with clients built on libopenigtlink (the
// library 3D Slicer's OpenIGTLinkIF and PlusServer use). A scan runs in-process with the server
// on a free port; before it starts, four clients connect: one reads everything as Slicer would,
// one sends garbage, one never reads (a stalled viewer) and one too many. The reader gets CRC-
// checked IMAGE, TRANSFORM and POLYDATA messages; the IMAGE's placement agrees with the
// TRANSFORM of the same frame and the calibration; the bad clients are dropped and counted
// while the scan runs to its end.
#include <gtest/gtest.h>
#include <igtlClientSocket.h>
#include <igtlImageMessage.h>
#include <igtlMessageHeader.h>
#include <igtlPolyDataMessage.h>
#include <igtlTransformMessage.h>

#include <Eigen/Geometry>
#include <cstring>
#include <fstream>
#include <map>
#include <thread>

#include "pipeline/apps/igtl_output.h"
#include "pipeline/apps/source_factory.h"
#include "pipeline/config/config.h"
#include "pipeline/graph/pipeline.h"
#include "pipeline/igtl/igtl_points_packer.h"
#include "pipeline/sim/sim_config.h"

using namespace echosight;

namespace {

struct Seen {
  int images = 0, transforms = 0, polys = 0, crc_failures = 0;
  std::string image_name, transform_name, poly_name;
  int dims[3] = {0, 0, 0};
  int scalar_type = 0;
  std::size_t poly_points = 0;
  // Per time stamp (ns): the TRANSFORM's matrix and the IMAGE's, to check one against the other.
  std::map<std::uint64_t, Eigen::Matrix4d> transforms_at, images_at;
  float spacing[3] = {0, 0, 0};
};

Eigen::Matrix4d to_eigen(const igtl::Matrix4x4& m) {
  Eigen::Matrix4d e;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) e(r, c) = m[r][c];
  return e;
}

std::uint64_t stamp_ns(igtl::MessageBase* m) {
  igtlUint32 s = 0, ns = 0;
  igtl::TimeStamp::Pointer t = igtl::TimeStamp::New();
  m->GetTimeStamp(t);
  t->GetTimeStamp(&s, &ns);
  return static_cast<std::uint64_t>(s) * 1'000'000'000ull + ns;
}

void read_all(igtl::ClientSocket* sock, Seen* out) {
  for (;;) {
    igtl::MessageHeader::Pointer h = igtl::MessageHeader::New();
    h->InitPack();
    if (sock->Receive(h->GetPackPointer(), h->GetPackSize()) != h->GetPackSize()) return;
    h->Unpack();
    const std::string type = h->GetDeviceType();
    if (type == "IMAGE" && out->images >= 60) {
      // Enough images checked: the rest are skipped unread so this reader (slower under the
      // sanitizers) keeps up and is not taken for a stalled one.
      ++out->images;
      sock->Skip(h->GetBodySizeToRead(), 1);
    } else if (type == "IMAGE") {
      igtl::ImageMessage::Pointer m = igtl::ImageMessage::New();
      m->SetMessageHeader(h);
      m->AllocatePack();
      if (sock->Receive(m->GetPackBodyPointer(), m->GetPackBodySize()) != m->GetPackBodySize())
        return;
      if (!(m->Unpack(1) & igtl::MessageHeader::UNPACK_BODY)) {
        ++out->crc_failures;
        continue;
      }
      ++out->images;
      out->image_name = m->GetDeviceName();
      m->GetDimensions(out->dims);
      m->GetSpacing(out->spacing);
      out->scalar_type = m->GetScalarType();
      igtl::Matrix4x4 mat;
      m->GetMatrix(mat);
      out->images_at[stamp_ns(m)] = to_eigen(mat);
    } else if (type == "TRANSFORM") {
      igtl::TransformMessage::Pointer m = igtl::TransformMessage::New();
      m->SetMessageHeader(h);
      m->AllocatePack();
      if (sock->Receive(m->GetPackBodyPointer(), m->GetPackBodySize()) != m->GetPackBodySize())
        return;
      if (!(m->Unpack(1) & igtl::MessageHeader::UNPACK_BODY)) {
        ++out->crc_failures;
        continue;
      }
      ++out->transforms;
      out->transform_name = m->GetDeviceName();
      igtl::Matrix4x4 mat;
      m->GetMatrix(mat);
      out->transforms_at[stamp_ns(m)] = to_eigen(mat);
    } else if (type == "POLYDATA") {
      igtl::PolyDataMessage::Pointer m = igtl::PolyDataMessage::New();
      m->SetMessageHeader(h);
      m->AllocatePack();
      if (sock->Receive(m->GetPackBodyPointer(), m->GetPackBodySize()) != m->GetPackBodySize())
        return;
      if (!(m->Unpack(1) & igtl::MessageHeader::UNPACK_BODY)) {
        ++out->crc_failures;
        continue;
      }
      ++out->polys;
      out->poly_name = m->GetDeviceName();
      if (m->GetPoints())
        out->poly_points = static_cast<std::size_t>(m->GetPoints()->GetNumberOfPoints());
    } else {
      sock->Skip(h->GetBodySizeToRead(), 1);
    }
  }
}

}  // namespace

TEST(IgtlServer, ASlicerStyleClientGetsImagePoseAndMapAndBadClientsAreDropped) {
  ConfigResult cr = load_config("");
  ASSERT_TRUE(cr.errors.empty());
  Config cfg = cr.config;
  cfg.sim = quick_sim_config();
  cfg.sim.trajectory.pass_length_scale = 0.3;  // half the quick scan: ~300 frames
  cfg.run.realtime_playback = false;
  cfg.igtl.enabled = true;
  cfg.igtl.bind = "127.0.0.1";
  cfg.igtl.port = 0;              // any free port
  cfg.igtl.image_rate_hz = 1000;  // every frame: enough data to fill a stalled client's buffer
  cfg.igtl.cloud_period_s = 0.2;
  cfg.igtl.max_clients = 3;
  cfg.igtl.client_buffer_mib = 8;
  Sources src = make_sources(cfg);
  Pipeline p(cfg, std::move(src.frames), std::move(src.poses), false, false);
  auto out = std::make_unique<IgtlOutput>(cfg, &p);
  const int port = out->server().port();
  ASSERT_GT(port, 0);

  igtl::ClientSocket::Pointer reader = igtl::ClientSocket::New();
  ASSERT_EQ(reader->ConnectToServer("127.0.0.1", port), 0);
  igtl::ClientSocket::Pointer garbage = igtl::ClientSocket::New();
  ASSERT_EQ(garbage->ConnectToServer("127.0.0.1", port), 0);
  igtl::ClientSocket::Pointer stalled = igtl::ClientSocket::New();
  ASSERT_EQ(stalled->ConnectToServer("127.0.0.1", port), 0);
  igtl::ClientSocket::Pointer extra = igtl::ClientSocket::New();
  ASSERT_EQ(extra->ConnectToServer("127.0.0.1", port), 0);  // the kernel's backlog takes it
  // Not OpenIGTLink: version 0xFFFF.
  std::uint8_t junk[58];
  std::memset(junk, 0xFF, sizeof junk);
  ASSERT_EQ(garbage->Send(junk, sizeof junk), 1);

  Seen seen;
  std::thread client([&] { read_all(reader, &seen); });
  p.start();
  p.join();
  const auto& server = out->server();
  EXPECT_EQ(server.clients().accepted(), 3u);
  EXPECT_EQ(server.clients().refused(), 1u);
  EXPECT_EQ(server.clients().dropped_garbage(), 1u);
  EXPECT_EQ(server.clients().dropped_stalled(), 1u)
      << server.clients().bytes_sent() << " bytes sent";
  const auto totals = p.frame_totals();
  EXPECT_GT(totals.used, 100u);
  EXPECT_EQ(totals.dropped, 0u) << "the clients never touched the scan";
  EXPECT_EQ(server.transforms_sent(), totals.used) << "a TRANSFORM per frame used";
  out.reset();  // closes the sockets: the reader sees the end
  client.join();

  EXPECT_EQ(seen.crc_failures, 0);
  EXPECT_EQ(static_cast<std::uint64_t>(seen.transforms), totals.used);
  EXPECT_GT(seen.images, 50);
  EXPECT_GE(seen.polys, 1);
  EXPECT_EQ(seen.image_name, "Image_Reference");
  EXPECT_EQ(seen.transform_name, "ProbeToReference");
  EXPECT_EQ(seen.poly_name, "echosight_map");
  EXPECT_EQ(seen.dims[0], cfg.fan.image_width);
  EXPECT_EQ(seen.dims[1], cfg.fan.image_height);
  EXPECT_EQ(seen.dims[2], 1);
  EXPECT_EQ(seen.scalar_type, igtl::ImageMessage::TYPE_UINT8);
  EXPECT_GT(seen.poly_points, 1000u);
  // Where Slicer puts a pixel: IGTL's origin is the image centre, axes unit vectors, spacing
  // apart. Pixel (0, 0) so placed must be ProbeToReference * ImageToProbe * (0, 0) (mm).
  const Eigen::Matrix4d image_to_probe = cfg.image_to_probe.matrix();
  int checked = 0;
  for (const auto& [t, im] : seen.images_at) {
    const auto tr = seen.transforms_at.find(t);
    ASSERT_NE(tr, seen.transforms_at.end()) << "an IMAGE without its frame's TRANSFORM";
    const Eigen::Vector3d centre = im.block<3, 1>(0, 3);
    const Eigen::Vector3d i = im.block<3, 1>(0, 0), j = im.block<3, 1>(0, 1);
    const Eigen::Vector3d corner = centre - i * seen.spacing[0] * 0.5 * (seen.dims[0] - 1) -
                                   j * seen.spacing[1] * 0.5 * (seen.dims[1] - 1);
    Eigen::Matrix4d probe_to_ref = tr->second;
    probe_to_ref.block<3, 1>(0, 3) /= 1000.0;  // back to metres
    const Eigen::Vector3d expect_m =
        (probe_to_ref * image_to_probe * Eigen::Vector4d(0, 0, 0, 1)).head<3>();
    EXPECT_LT((corner / 1000.0 - expect_m).norm(), 2e-5) << "pixel (0,0) misplaced at t " << t;
    // And the last pixel of the first row, along the image's i axis.
    const Eigen::Vector3d end = corner + i * seen.spacing[0] * (seen.dims[0] - 1);
    const Eigen::Vector3d expect_end =
        (probe_to_ref * image_to_probe * Eigen::Vector4d(seen.dims[0] - 1, 0, 0, 1)).head<3>();
    EXPECT_LT((end / 1000.0 - expect_end).norm(), 2e-5);
    if (++checked == 20) break;
  }
  EXPECT_EQ(checked, 20);
}

// The server's own POLYDATA packer writes what libopenigtlink's PolyDataMessage writes for the
// same points (which the server cannot use: it leaks on every Pack, igtl_points_packer.h).
TEST(IgtlPointsPacker, BytesAreLibopenigtlinksPolyDataForTheSamePoints) {
  const float pts[4][3] = {{1.5f, -2.f, 30.f}, {0.f, 0.f, 0.f}, {1e3f, 2e-3f, -7.f}, {5, 6, 7}};
  IgtlPointsPacker ours("echosight_map", 16);
  const TimeNs stamp = 1234 * kNsPerSecond + 567'890'123;
  const std::size_t n = ours.pack(
      stamp, 4,
      [](const void* ctx, std::size_t i, float* xyz) {
        std::memcpy(xyz, static_cast<const float(*)[3]>(ctx)[i], 12);
      },
      pts);
  ASSERT_GT(n, 58u);
  auto points = igtl::PolyDataPointArray::New();
  std::vector<igtlUint32> ids;
  for (int i = 0; i < 4; ++i) {
    points->AddPoint(pts[i][0], pts[i][1], pts[i][2]);
    ids.push_back(static_cast<igtlUint32>(i));
  }
  auto vertices = igtl::PolyDataCellArray::New();
  vertices->AddCell(4, ids.data());
  auto lib = igtl::PolyDataMessage::New();
  lib->SetDeviceName("echosight_map");
  lib->SetPoints(points);
  lib->SetVertices(vertices);
  igtl::TimeStamp::Pointer t = igtl::TimeStamp::New();
  t->SetTime(static_cast<igtlUint32>(1234), static_cast<igtlUint32>(567'890'123));
  lib->SetTimeStamp(t);
  lib->Pack();
  ASSERT_EQ(static_cast<std::size_t>(lib->GetPackSize()), n);
  EXPECT_EQ(std::memcmp(lib->GetPackPointer(), ours.data(), n), 0);
  EXPECT_EQ(ours.pack(stamp, 0, nullptr, nullptr), 0u) << "no empty POLYDATA";
  EXPECT_EQ(ours.pack(stamp, 17, nullptr, nullptr), 0u) << "more than it was sized for";
}

TEST(IgtlConfig, IgtlKeysAreReadAndBadOnesNamed) {
  const std::string dir = testing::TempDir();
  {
    std::ofstream f(dir + "/es_igtl_ok.toml");
    f << "[igtl]\nenabled = true\nbind = \"127.0.0.1\"\nport = 18999\nimage_rate_hz = 10\n"
         "image_name = \"US\"\n[threads.igtl]\ncore = 0\n";
  }
  const ConfigResult ok = load_config(dir + "/es_igtl_ok.toml");
  ASSERT_TRUE(ok.errors.empty()) << ok.errors[0];
  EXPECT_TRUE(ok.config.igtl.enabled);
  EXPECT_EQ(ok.config.igtl.port, 18999);
  EXPECT_EQ(ok.config.igtl.image_name, "US");
  EXPECT_EQ(ok.config.thread("igtl").core, 0);
  {
    std::ofstream f(dir + "/es_igtl_bad.toml");
    f << "[igtl]\nport = 70000\nimage_name = \"a_device_name_longer_than_20\"\nmax_client = 2\n";
  }
  const ConfigResult bad = load_config(dir + "/es_igtl_bad.toml");
  std::string all;
  for (const auto& e : bad.errors) all += e + "\n";
  EXPECT_NE(all.find("igtl.port"), std::string::npos) << all;
  EXPECT_NE(all.find("1..20 characters"), std::string::npos) << all;
  EXPECT_NE(all.find("did you mean igtl.max_clients"), std::string::npos) << all;
  // A port that cannot be bound is named at construction.
  IgtlParams p;
  p.bind = "256.0.0.1";
  EXPECT_THROW(IgtlClients(p.bind, 0, 1, 1024), std::runtime_error);
}

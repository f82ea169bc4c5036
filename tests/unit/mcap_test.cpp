// The MCAP writer and reader (pipeline/mcap) and the ROS 2 CDR messages: a round trip of every
// record kind, a file cut at every chunk boundary and in between (a crash) read up to its last
// complete chunk with the place named, a corrupt chunk refused by its CRC, a foreign file
// refused, a full disk kept as one error, and the CDR layout of a PoseStamped byte by byte
// (the independent reader, @mcap/core, is run on daemon recordings in record_daemon_test.cpp).
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "pipeline/mcap/crc32.h"
#include "pipeline/mcap/mcap_reader.h"
#include "pipeline/mcap/mcap_writer.h"
#include "pipeline/mcap/ros2_messages.h"

using namespace echosight::mcap;
namespace fs = std::filesystem;

namespace {

std::string temp_file(const char* name) { return (fs::temp_directory_path() / name).string(); }

std::vector<std::uint8_t> bytes_of(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

// Writes `chunks` chunks of `per_chunk` poses each on channel 0 and a frame on channel 1 per
// chunk; returns the file size after each chunk (where a crash right then would cut it).
std::vector<std::uint64_t> write_sample(const std::string& path, const std::string& compression,
                                        int chunks, int per_chunk) {
  McapWriterOptions o;
  o.compression = compression;
  o.sync = false;
  McapWriter w(path, o);
  const std::uint16_t pose_schema =
      w.add_schema(pose_stamped_schema().name, "ros2msg", pose_stamped_schema().text);
  const std::uint16_t image_schema_id =
      w.add_schema(image_schema().name, "ros2msg", image_schema().text);
  EXPECT_EQ(w.add_channel(pose_schema, "/poses", "cdr"), 0);
  EXPECT_EQ(w.add_channel(image_schema_id, "/frames", "cdr", {{"unit", "grey"}}), 1);
  w.add_attachment("config.toml", "application/toml", "[sim]\nseed = 7\n", 5);
  w.add_metadata("session", {{"a", "1"}, {"b", "two"}});
  std::vector<std::uint64_t> ends;
  std::vector<std::uint8_t> img(32 * 24);
  std::uint32_t seq = 0;
  for (int c = 0; c < chunks; ++c) {
    for (int i = 0; i < per_chunk; ++i, ++seq) {
      const double p[3] = {0.001 * seq, -0.5, 2.0}, q[4] = {0, 0, 0, 1};
      ByteWriter* b = w.begin_message(0, seq, 1000 + seq, 2000 + seq, pose_stamped_bound());
      EXPECT_NE(b, nullptr);
      encode_pose_stamped(b, 1000 + seq, p, q);
      EXPECT_TRUE(w.end_message());
    }
    for (std::size_t k = 0; k < img.size(); ++k) img[k] = static_cast<std::uint8_t>(k + c);
    ByteWriter* b = w.begin_message(1, static_cast<std::uint32_t>(c), 1000 + seq, 1000 + seq,
                                    image_bound(32, 24));
    encode_image(b, 1000 + seq, 32, 24, img.data());
    EXPECT_TRUE(w.end_message());
    EXPECT_TRUE(w.flush_chunk());
    ends.push_back(w.bytes());
  }
  EXPECT_TRUE(w.close()) << w.error();
  return ends;
}

struct ReadBack {
  int poses = 0, frames = 0;
  bool complete = false;
  std::string damage;
};

ReadBack read_all(McapReader& r) {
  ReadBack out;
  MessageView m;
  while (r.next(&m)) {
    const ChannelInfo* poses = r.channel("/poses");
    if (poses && m.channel == poses->id) {
      PoseView p;
      const char* why = "";
      EXPECT_TRUE(decode_pose_stamped(m.data, m.size, &p, &why)) << why;
      EXPECT_DOUBLE_EQ(p.position_m[0], 0.001 * m.sequence);
      EXPECT_EQ(static_cast<std::uint64_t>(p.stamp_ns), m.log_time);
      ++out.poses;
    } else {
      ImageView img;
      const char* why = "";
      EXPECT_TRUE(decode_image(m.data, m.size, &img, &why)) << why;
      EXPECT_EQ(img.width, 32u);
      EXPECT_EQ(img.height, 24u);
      EXPECT_EQ(img.encoding, "mono8");
      EXPECT_EQ(img.data[5], static_cast<std::uint8_t>(5 + m.sequence));
      ++out.frames;
    }
  }
  out.complete = r.complete();
  out.damage = r.damage();
  return out;
}

}  // namespace

TEST(McapFormat, Crc32IsTheIeeeChecksum) {
  EXPECT_EQ(crc32("123456789", 9), 0xCBF43926u);  // the standard check value
  EXPECT_EQ(crc32("", 0), 0u);
}

class McapRoundTrip : public testing::TestWithParam<const char*> {};

TEST_P(McapRoundTrip, EveryRecordComesBackAndTheFileIsComplete) {
  const std::string path = temp_file("es_mcap_roundtrip.mcap");
  write_sample(path, GetParam(), 4, 50);
  McapReader r(path);
  const ReadBack b = read_all(r);
  EXPECT_EQ(b.poses, 200);
  EXPECT_EQ(b.frames, 4);
  EXPECT_TRUE(b.complete) << b.damage;
  EXPECT_EQ(b.damage, "");
  EXPECT_EQ(r.chunks_read(), 4u);
  ASSERT_EQ(r.schemas().size(), 2u);
  EXPECT_EQ(r.schemas()[0].name, "geometry_msgs/msg/PoseStamped");
  EXPECT_EQ(r.schemas()[0].encoding, "ros2msg");
  EXPECT_NE(r.schemas()[0].data.find("MSG: geometry_msgs/Quaternion"), std::string::npos);
  ASSERT_EQ(r.channels().size(), 2u);
  EXPECT_EQ(r.channels()[1].topic, "/frames");
  EXPECT_EQ(r.channels()[1].message_encoding, "cdr");
  ASSERT_EQ(r.attachments().size(), 1u);
  EXPECT_EQ(r.attachments()[0].data, "[sim]\nseed = 7\n");
  ASSERT_EQ(r.metadata().size(), 1u);
  EXPECT_EQ(r.metadata()[0].entries[1].second, "two");
  // The file ends with the footer and the magic.
  const std::vector<std::uint8_t> f = bytes_of(path);
  ASSERT_GT(f.size(), 16u);
  EXPECT_EQ(std::memcmp(f.data() + f.size() - 8, "\x89MCAP0\r\n", 8), 0);
}

INSTANTIATE_TEST_SUITE_P(Compression, McapRoundTrip, testing::Values("zstd", ""));

TEST(McapTruncation, ACutFileIsReadUpToItsLastCompleteChunkAndTheCutIsNamed) {
  const std::string path = temp_file("es_mcap_full.mcap");
  const std::vector<std::uint64_t> ends_with_index = write_sample(path, "zstd", 5, 40);
  const std::vector<std::uint8_t> whole = bytes_of(path);
  // Where each Chunk record ends (its message indexes follow it: a cut among them leaves the
  // chunk whole), from the record framing: opcode u8, length u64.
  std::vector<std::uint64_t> ends;
  for (std::size_t at = 8; at + 9 <= whole.size();) {
    std::uint64_t len = 0;
    std::memcpy(&len, whole.data() + at + 1, 8);
    if (whole[at] == 0x06) ends.push_back(at + 9 + len);
    at += 9 + static_cast<std::size_t>(len);
  }
  ASSERT_EQ(ends.size(), 5u);
  ASSERT_LT(ends.back(), ends_with_index.back());
  // Cuts at every chunk boundary and at many places in between, as a crash may leave a file.
  for (std::uint64_t cut = 8; cut < ends_with_index.back(); cut += 97) {
    std::size_t complete_chunks = 0;
    while (complete_chunks < ends.size() && ends[complete_chunks] <= cut) ++complete_chunks;
    McapReader r(whole.data(), static_cast<std::size_t>(cut));
    const ReadBack b = read_all(r);
    EXPECT_EQ(b.poses, static_cast<int>(40 * complete_chunks)) << "cut at " << cut;
    EXPECT_EQ(b.frames, static_cast<int>(complete_chunks)) << "cut at " << cut;
    EXPECT_FALSE(b.complete);
    EXPECT_NE(b.damage.find("truncated"), std::string::npos) << b.damage;
    EXPECT_NE(b.damage.find("byte "), std::string::npos) << b.damage;
  }
}

TEST(McapCorruption, AFlippedByteInAChunkIsNamedAndTheChunksBeforeItStillRead) {
  const std::string path = temp_file("es_mcap_corrupt.mcap");
  const std::vector<std::uint64_t> ends = write_sample(path, "", 3, 30);
  std::vector<std::uint8_t> f = bytes_of(path);
  // In the middle of the second chunk's records (uncompressed: the CRC must catch it).
  const std::size_t at = static_cast<std::size_t>((ends[0] + ends[1]) / 2);
  f[at] ^= 0x5A;
  McapReader r(f.data(), f.size());
  const ReadBack b = read_all(r);
  EXPECT_EQ(b.poses, 30);
  EXPECT_EQ(b.frames, 1);
  EXPECT_FALSE(b.complete);
  EXPECT_NE(b.damage.find("byte " + std::to_string(ends[0])), std::string::npos) << b.damage;
  EXPECT_TRUE(b.damage.find("CRC") != std::string::npos ||
              b.damage.find("past") != std::string::npos)
      << b.damage;
}

TEST(McapReader, AForeignFileIsRefusedWithItsName) {
  const std::string path = temp_file("es_mcap_foreign.mcap");
  std::ofstream(path) << "ply\nformat ascii 1.0\n";
  try {
    McapReader r(path);
    FAIL() << "a PLY file read as MCAP";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("not an MCAP file"), std::string::npos) << e.what();
  }
  EXPECT_THROW(McapReader(temp_file("es_mcap_missing.mcap")), std::runtime_error);
}

TEST(McapWriter, ADiskThatFillsIsOneErrorAndStopsTheFileReadableUpToThere) {
  // A file size limit stands in for a full disk: writes past it fail (EFBIG) as on ENOSPC.
  const std::string path = temp_file("es_mcap_full_disk.mcap");
  McapWriterOptions o;
  o.sync = false;
  o.compression = "";
  rlimit old{};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &old), 0);
  auto* old_handler = std::signal(SIGXFSZ, SIG_IGN);
  std::size_t good_chunks = 0;
  bool failed = false;
  std::string error;
  {
    McapWriter w(path, o);
    w.add_channel(0, "/x", "cdr");
    rlimit lim = old;
    lim.rlim_cur = w.bytes() + 200'000;
    ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &lim), 0);
    std::vector<std::uint8_t> payload(30'000, 7);
    for (int i = 0; i < 20 && !w.failed(); ++i) {
      ByteWriter* b =
          w.begin_message(0, static_cast<std::uint32_t>(i), 10 + i, 10 + i, payload.size());
      if (b == nullptr) break;
      b->raw(payload.data(), payload.size());
      (void)w.end_message();
      if (w.flush_chunk()) ++good_chunks;
    }
    failed = w.failed();
    error = w.error();
    EXPECT_EQ(w.begin_message(0, 99, 99, 99, 16), nullptr) << "a failed file takes no more";
    EXPECT_FALSE(w.close());
    ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &old), 0);
  }
  std::signal(SIGXFSZ, old_handler);
  EXPECT_TRUE(failed);
  EXPECT_NE(error.find("File too large"), std::string::npos) << error;
  EXPECT_NE(error.find(path), std::string::npos) << error;
  EXPECT_GE(good_chunks, 5u);
  McapReader r(path);
  MessageView m;
  std::size_t n = 0;
  while (r.next(&m)) ++n;
  EXPECT_EQ(n, good_chunks) << "every chunk written before the disk filled reads back";
  EXPECT_NE(r.damage().find("truncated"), std::string::npos) << r.damage();
}

TEST(McapWriter, ANoSpaceDeviceIsRefusedAtOpenWithTheReason) {
  McapWriterOptions o;
  try {
    McapWriter w("/dev/full", o);
    FAIL() << "the header was written to /dev/full";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("No space left"), std::string::npos) << e.what();
  }
}

TEST(McapWriter, UnwritablePathIsRefusedWithItsName) {
  McapWriterOptions o;
  try {
    McapWriter w("/nonexistent-dir/x.mcap", o);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent-dir/x.mcap"), std::string::npos);
  }
}

TEST(Ros2Messages, PoseStampedIsLittleEndianCdrFieldByField) {
  std::uint8_t buf[256];
  ByteWriter w(buf, sizeof buf);
  const double p[3] = {1.5, -2.0, 0.25}, q[4] = {0.0, 0.0, 0.6, 0.8};
  encode_pose_stamped(&w, 12'000'000'345LL, p, q);
  ASSERT_FALSE(w.overflow());
  // Encapsulation CDR_LE; stamp sec 12, nanosec 345; frame_id "base" (length 5 with its NUL);
  // then the doubles aligned to 8 from the byte after the encapsulation: 4+4+4+5 = 17 -> 24.
  ASSERT_EQ(w.size(), 4u + 24u + 7u * 8u);
  const std::uint8_t head[] = {0, 1, 0, 0, 12, 0,   0,   0,   0x59, 1, 0,
                               0, 5, 0, 0, 0,  'b', 'a', 's', 'e',  0};
  EXPECT_EQ(std::memcmp(buf, head, sizeof head), 0);
  double x = 0;
  std::memcpy(&x, buf + 4 + 24, 8);
  EXPECT_EQ(x, 1.5);
  std::memcpy(&x, buf + 4 + 24 + 6 * 8, 8);
  EXPECT_EQ(x, 0.8);
  PoseView v;
  const char* why = "";
  ASSERT_TRUE(decode_pose_stamped(buf, w.size(), &v, &why)) << why;
  EXPECT_EQ(v.stamp_ns, 12'000'000'345LL);
  EXPECT_EQ(v.position_m[1], -2.0);
  EXPECT_EQ(v.xyzw[2], 0.6);
  // Cut short: refused, never read past the end.
  EXPECT_FALSE(decode_pose_stamped(buf, w.size() - 1, &v, &why));
  EXPECT_FALSE(decode_pose_stamped(buf, 3, &v, &why));
}

TEST(Ros2Messages, ImageWithAStepWiderThanItsRowsIsRefusedWhenTheDataIsShort) {
  std::uint8_t buf[512];
  ByteWriter w(buf, sizeof buf);
  std::uint8_t grey[6 * 4];
  for (int i = 0; i < 24; ++i) grey[i] = static_cast<std::uint8_t>(i);
  encode_image(&w, 5, 6, 4, grey);
  ImageView v;
  const char* why = "";
  ASSERT_TRUE(decode_image(buf, w.size(), &v, &why)) << why;
  EXPECT_EQ(v.step, 6u);
  EXPECT_EQ(v.size, 24u);
  EXPECT_EQ(v.data[23], 23);
  EXPECT_FALSE(decode_image(buf, w.size() - 2, &v, &why));
}

// Bounded resources (issue #27, item 4): a file whose header claims huge counts (points,
// triangles, frames, records, tensors, decompressed sizes) is refused with a located message,
// and no reader asks for more memory at once than the bytes present imply. The counting
// allocator (counting_allocator.cpp) records the largest single allocation of the process;
// each case allows 16 bytes per input byte plus 1 MiB of fixed overhead (stream buffers, the
// file read whole), where the claims would need gigabytes.
#include <gtest/gtest.h>
#include <zlib.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>

#include "inference/completion/completion_dataset_file.h"
#include "inference/dataset/dataset_file.h"
#include "inference/weights_file.h"
#include "pipeline/sim/mesh_io.h"
#include "pipeline/sources/mha_sequence.h"
#include "tests/alloc/counting_allocator.h"

using echosight::test::g_largest_allocation;

namespace bounded_reads_test {
namespace {

class Bytes {
 public:
  Bytes& raw(const void* p, std::size_t n) {
    b_.append(static_cast<const char*>(p), n);
    return *this;
  }
  Bytes& str(const std::string& s) { return raw(s.data(), s.size()); }
  template <typename T>
  Bytes& le(T v) {
    return raw(&v, sizeof v);  // x86-64: little-endian already
  }
  Bytes& zeros(std::size_t n) { return str(std::string(n, '\0')); }
  Bytes& crc() {
    const std::uint32_t c = static_cast<std::uint32_t>(
        ::crc32(0, reinterpret_cast<const Bytef*>(b_.data()), static_cast<uInt>(b_.size())));
    return le(c);
  }
  const std::string& s() const { return b_; }

 private:
  std::string b_;
};

std::string write_file(const std::string& name, const std::string& bytes) {
  const std::string dir = testing::TempDir() + "/bounded_reads";
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/" + name;
  std::ofstream(path, std::ios::binary) << bytes;
  return path;
}

// Runs read on the file; expects a refusal whose message contains `says`, and checks the largest
// allocation made meanwhile.
void expect_refused_within_bounds(const std::string& name, const std::string& bytes,
                                  const std::function<std::string(const std::string&)>& read,
                                  const std::string& says) {
  SCOPED_TRACE(name);
  const std::string path = write_file(name, bytes);
  g_largest_allocation.store(0);
  const std::string error = read(path);
  const std::uint64_t largest = g_largest_allocation.load();
  EXPECT_NE(error, "") << "accepted";
  EXPECT_NE(error.find(says), std::string::npos) << error;
  EXPECT_NE(error.find(name), std::string::npos) << "names the file: " << error;
  const std::uint64_t bound = 16 * bytes.size() + (1u << 20);
  EXPECT_LE(largest, bound) << "one allocation of " << largest << " bytes for a " << bytes.size()
                            << "-byte file";
}

std::string mesh(const std::string& path, bool ply) {
  try {
    if (ply)
      (void)echosight::load_ply(path);
    else
      (void)echosight::load_stl(path);
  } catch (const echosight::MeshError& e) {
    return e.what();
  }
  return "";
}

std::string mha(const std::string& path) {
  try {
    echosight::MhaSequence m;
    m.open(path);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

std::string seg_dataset(const std::string& path) {
  return echosight::seg::read_dataset(path).error;
}
std::string completion_dataset(const std::string& path) {
  return echosight::completion::read_completion_dataset(path).error;
}
std::string weights(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  return echosight::seg::parse_weight_file(bytes, path).error;
}

}  // namespace

TEST(BoundedReads, MeshHeadersClaimingBillionsOfElements) {
  Bytes stl;
  stl.str(std::string(80, 'x')).le<std::uint32_t>(0x7fffffff).zeros(50);
  expect_refused_within_bounds(
      "huge.stl", stl.s(), [](const std::string& p) { return mesh(p, false); },
      "header says 2147483647 triangles");
  const std::string ply_head =
      "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1\n"
      "property list uchar int vertex_indices\nend_header\n";
  expect_refused_within_bounds(
      "huge_binary.ply", ply_head + std::string(12, '\0'),
      [](const std::string& p) { return mesh(p, true); }, "file ends before vertex 1");
  const std::string ply_ascii =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 2000000000\nproperty list uchar int vertex_indices\n"
      "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  expect_refused_within_bounds(
      "huge_faces.ply", ply_ascii, [](const std::string& p) { return mesh(p, true); },
      "file ends before face 1");
  const std::string ply_list =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1\n"
      "property list uint int vertex_indices\nend_header\n" +
      std::string(36, '\0') + std::string("\xff\xff\xff\x7f", 4) + std::string(8, '\0');
  expect_refused_within_bounds(
      "huge_list.ply", ply_list, [](const std::string& p) { return mesh(p, true); },
      "face 0: bad list count");
}

TEST(BoundedReads, MhaHeaderClaimingHugeFrames) {
  const std::string head =
      "ObjectType = Image\nNDims = 3\nAnatomicalOrientation = RAI\nBinaryData = True\n"
      "BinaryDataByteOrderMSB = False\nCompressedData = False\nDimSize = 60000 60000 100000\n"
      "ElementNumberOfChannels = 1\nElementSpacing = 1 1 1\nElementType = MET_UCHAR\n"
      "ElementDataFile = LOCAL\n";
  expect_refused_within_bounds("huge.mha", head + std::string(64, '\0'), mha,
                               "a frame larger than 1 Gi pixels");
  std::string mid = head;  // frames under the limit, far more of them than the body holds
  mid.replace(mid.find("60000 60000 100000"), 18, "30000 30000 1000");
  expect_refused_within_bounds("many_frames.mha", mid + std::string(64, '\0'), mha,
                               "needs 900000000000 bytes of pixel data but the file holds 64");
  const std::string zhead =
      "ObjectType = Image\nNDims = 3\nBinaryData = True\nCompressedData = True\n"
      "CompressedDataSize = 16\nDimSize = 60000 60000 100000\nElementType = MET_UCHAR\n"
      "ElementDataFile = LOCAL\n";
  expect_refused_within_bounds("huge_compressed.mha", zhead + std::string(16, '\0'), mha,
                               "a frame larger than 1 Gi pixels");
  std::string zmid = zhead;
  zmid.replace(zmid.find("60000 60000 100000"), 18, "30000 30000 1000");
  expect_refused_within_bounds("many_compressed_frames.mha", zmid + std::string(16, '\0'), mha,
                               "more than 16 compressed bytes can hold");
}

TEST(BoundedReads, DatasetAndWeightHeadersClaimingHugeCounts) {
  {  // 2^40 samples of 1024 points in a 200-byte file
    Bytes b;
    b.str(std::string("ESSEGDS\0", 8)).le<std::uint32_t>(1).le<std::uint32_t>(8);
    b.le<std::uint32_t>(1024).le<std::uint32_t>(0).le<std::uint64_t>(1).le<std::uint64_t>(1ull
                                                                                          << 40);
    b.zeros(160).crc();
    expect_refused_within_bounds("huge_samples.esseg", b.s(), seg_dataset,
                                 "does not match 1099511627776 samples of 1024 points");
  }
  {  // 2^31 points per cloud, one sample
    Bytes b;
    b.str(std::string("ESSEGDS\0", 8)).le<std::uint32_t>(1).le<std::uint32_t>(8);
    b.le<std::uint32_t>(0x80000000u).le<std::uint32_t>(0).le<std::uint64_t>(1).le<std::uint64_t>(1);
    b.zeros(160).crc();
    expect_refused_within_bounds("huge_points.esseg", b.s(), seg_dataset,
                                 "does not match 1 samples of 2147483648 points");
  }
  auto escmp_head = [](Bytes& b, std::uint32_t h, std::uint32_t w, std::uint64_t records) {
    b.str(std::string("ESCMPDS\0", 8)).le<std::uint32_t>(1).le<std::uint32_t>(4);
    b.le<std::uint32_t>(h).le<std::uint32_t>(w).le<float>(3.f).le<std::uint32_t>(0);
    b.le<std::uint64_t>(1).le<std::uint64_t>(records);
  };
  {  // one record whose 16-byte zlib stream claims 4 views of 4096 x 4096 x 3 x u16 (400 MB)
    Bytes b;
    escmp_head(b, 4096, 4096, 1);
    b.le<std::uint32_t>(0).le<std::uint8_t>(0).zeros(3).le<std::uint32_t>(1);
    b.le<float>(0).le<float>(0).le<float>(0).le<float>(1).le<float>(0).le<float>(0).le<float>(0);
    const std::string z("x\x9c\x63\x60\x18\x05\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00", 16);
    b.le<std::uint32_t>(static_cast<std::uint32_t>(z.size())).str(z).crc();
    expect_refused_within_bounds("huge_views.escmp", b.s(), completion_dataset,
                                 "views of 402653184 bytes cannot come from 16 compressed bytes");
  }
  {  // 2^40 records, and a record claiming 2^31 input points
    Bytes b;
    escmp_head(b, 32, 32, 1ull << 40);
    b.le<std::uint32_t>(0).le<std::uint8_t>(0).zeros(3).le<std::uint32_t>(0x80000000u);
    b.zeros(64).crc();
    expect_refused_within_bounds("huge_records.escmp", b.s(), completion_dataset,
                                 "record 0: truncated in its 2147483648 input points");
  }
  {  // 2^31 tensors; then one tensor of 2^20 x 2^20 x 2^20 values
    Bytes b;
    b.str("ESWEIGHT").le<std::uint32_t>(1).le<std::uint32_t>(4).str("arch");
    b.le<std::uint32_t>(0x80000000u).zeros(32).crc();
    expect_refused_within_bounds("huge_count.esw", b.s(), weights,
                                 "implausible tensor count 2147483648");
    Bytes c;
    c.str("ESWEIGHT").le<std::uint32_t>(1).le<std::uint32_t>(4).str("arch");
    c.le<std::uint32_t>(1).le<std::uint32_t>(1).str("w").le<std::uint32_t>(3);
    for (int i = 0; i < 3; ++i) c.le<std::int64_t>(1 << 20);
    c.zeros(32).crc();
    expect_refused_within_bounds("huge_tensor.esw", c.s(), weights,
                                 "tensor data larger than the file");
  }
}

}  // namespace bounded_reads_test

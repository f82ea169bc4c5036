// The weight file refuses truncated, foreign, other-version, corrupt and mismatched files.
#include "inference/weights_file.h"

#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <limits>
#include <utility>

#include "inference/kernel/pointnet_kernel.h"
#include "inference/seg_classes.h"

using namespace echosight::seg;

namespace {
WeightFile small_file() {
  WeightFile w;
  w.architecture = "test-arch";
  w.tensors.push_back({"a.weight", {2, 3}, {1, 2, 3, 4, 5, 6}});
  w.tensors.push_back({"a.bias", {2}, {-1, 1}});
  return w;
}
std::string bytes_of(const WeightFile& w) {
  const std::string path = testing::TempDir() + "/w.esw";
  EXPECT_EQ(write_weight_file(path, w), "");
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}
std::string error_of(const std::string& bytes) { return parse_weight_file(bytes, "f.esw").error; }
bool has(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}
}  // namespace

TEST(WeightFile, RoundTrips) {
  const WeightLoad r = parse_weight_file(bytes_of(small_file()), "f");
  ASSERT_EQ(r.error, "");
  EXPECT_EQ(r.file.architecture, "test-arch");
  ASSERT_EQ(r.file.tensors.size(), 2u);
  EXPECT_EQ(r.file.tensors[0].shape, (std::vector<std::int64_t>{2, 3}));
  EXPECT_EQ(r.file.tensors[0].data[5], 6.0f);
  EXPECT_EQ(r.file.find("a.bias")->data[0], -1.0f);
}

TEST(WeightFile, RefusesTruncatedFiles) {
  const std::string b = bytes_of(small_file());
  for (std::size_t n :
       {std::size_t{0}, std::size_t{5}, std::size_t{20}, b.size() / 2, b.size() - 1}) {
    const std::string e = error_of(b.substr(0, n));
    EXPECT_TRUE(has(e, "truncated")) << n << ": " << e;
  }
  EXPECT_TRUE(has(error_of(b + "xx"), "trailing bytes"));
}

TEST(WeightFile, RefusesBadMagicWrongVersionBadChecksum) {
  std::string b = bytes_of(small_file());
  std::string m = b;
  m[1] = 'Z';
  EXPECT_TRUE(has(error_of(m), "bad magic"));
  std::string v = b;
  v[8] = 2;
  EXPECT_TRUE(has(error_of(v), "version 2")) << error_of(v);
  std::string c = b;
  c[c.size() - 8] ^= 0x10;  // a data byte
  EXPECT_TRUE(has(error_of(c), "checksum")) << error_of(c);
  EXPECT_TRUE(has(read_weight_file("/nonexistent/x.esw").error, "cannot open"));
}

TEST(WeightFile, KernelRefusesShapeMismatchAndUnknownArchitecture) {
  WeightFile w = small_file();
  std::string error;
  EXPECT_EQ(PointNetKernel::load(w, &error), nullptr);
  EXPECT_TRUE(has(error, "not pointnet_seg_v1")) << error;
  const PointNetSpec cpu = PointNetSpec::cpu(kSegClassCount);
  w.architecture = cpu.architecture();
  w.tensors.clear();
  for (const DenseLayer& d : cpu.layers()) {
    const int in = d.name == "mlp2.1" ? d.in + 1 : d.in;  // one wrong shape
    w.tensors.push_back(
        {d.name + ".weight", {d.out, in}, std::vector<float>(std::size_t(d.out * in))});
    w.tensors.push_back({d.name + ".bias", {d.out}, std::vector<float>(std::size_t(d.out))});
    if (d.batch_norm_relu)
      for (const char* s : {".bn.weight", ".bn.bias", ".bn.running_mean", ".bn.running_var"})
        w.tensors.push_back({d.name + s, {d.out}, std::vector<float>(std::size_t(d.out), 1.0f)});
  }
  const WeightLoad r = parse_weight_file(bytes_of(w), "f");
  ASSERT_EQ(r.error, "");
  EXPECT_EQ(PointNetKernel::load(r.file, &error), nullptr);
  EXPECT_TRUE(has(error, "'mlp2.1.weight' has shape [64,33]")) << error;
  std::erase_if(w.tensors, [](const WeightTensor& t) { return t.name == "mlp2.1.weight"; });
  EXPECT_EQ(PointNetKernel::load(w, &error), nullptr);
  EXPECT_TRUE(has(error, "missing tensor")) << error;
  // Right shapes, one NaN weight, then a running variance of -1 (a NaN scale once folded):
  // refused, the layer named.
  WeightFile good = r.file;
  for (WeightTensor& t : good.tensors) {
    if (t.name != "mlp2.1.weight") continue;
    t.shape = {64, 32};
    t.data.assign(64 * 32, 0.5f);
  }
  ASSERT_NE(PointNetKernel::load(good, &error), nullptr) << error;
  for (const auto& [name, index] : {std::pair<std::string, std::size_t>{"head.1.weight", 7},
                                    {"tnet.conv2.bn.running_var", 3}}) {
    WeightFile bad = good;
    for (WeightTensor& t : bad.tensors)
      if (t.name == name)
        t.data[index] =
            name.find("var") != std::string::npos ? -1.0f : std::numeric_limits<float>::quiet_NaN();
    EXPECT_EQ(PointNetKernel::load(bad, &error), nullptr) << name;
    const std::string layer =
        name.substr(0, name.find(name.find(".bn.") != std::string::npos ? ".bn." : ".weight"));
    EXPECT_TRUE(has(error, "layer '" + layer + "' has a non-finite")) << error;
  }
}

TEST(PointNetSpec, ArchitectureStringRoundTrips) {
  for (const PointNetSpec& s : {PointNetSpec::paper(8), PointNetSpec::cpu(5)}) {
    std::string error;
    const auto p = PointNetSpec::parse(s.architecture(), &error);
    ASSERT_TRUE(p) << error;
    EXPECT_EQ(p->architecture(), s.architecture());
  }
  std::string error;
  EXPECT_FALSE(PointNetSpec::parse("pointnet_seg_v1 classes=8 mlp1=a", &error));
  EXPECT_TRUE(has(error, "mlp1"));
}

// skip is optional (files written before it had none) and written only when set; it must leave
// mlp2's last layer as the global feature.
TEST(PointNetSpec, SkipIsOptionalAndBounded) {
  PointNetSpec s = PointNetSpec::cpu(8);
  s.skip = 0;
  EXPECT_EQ(s.architecture().find("skip"), std::string::npos);
  s.skip = 2;
  std::string error;
  auto p = PointNetSpec::parse(s.architecture(), &error);
  ASSERT_TRUE(p) << error;
  EXPECT_EQ(p->skip, 2);
  EXPECT_EQ(p->local_width(), 32 + 32 + 64);
  EXPECT_EQ(p->layers()[p->layers().size() - 4].in, 128 + 512);  // head.0: [local, global]
  s.skip = 3;
  EXPECT_FALSE(PointNetSpec::parse(s.architecture(), &error));
  EXPECT_TRUE(has(error, "'skip' is 3")) << error;
  s.skip = 0;
  EXPECT_FALSE(PointNetSpec::parse(s.architecture() + " skip=-1", &error));
  EXPECT_TRUE(has(error, "'skip' has bad value '-1'")) << error;
}

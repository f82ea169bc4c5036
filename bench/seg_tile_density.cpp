// echosight_seg_tile_density: how much of each PointNet layer's input the zero-skipping GEMM
// (inference/kernel/packed_gemm.h, set_skip_zeros) still multiplies, on real clouds.
// For every layer that reads a ReLU'd activation, over the clouds of a dataset split: the
// fraction of non-zero entries (a point's own: what a per-point sparse kernel would multiply)
// and, for tiles of consecutive points, the fraction of (depth, point) pairs in the union of
// the tile's non-zero depths (what the tiled GEMM multiplies), with the points in the
// sampler's order, in Morton order (what the kernel runs), in Hilbert order, and in Morton
// order with tiles of three. Also the multiply-adds per cloud the kernel is left with.
// A diagnostic for docs/benchmarks.md; it evaluates the network in float with Eigen, layer by
// layer, from the weight file's unfolded tensors (batch norm applied as the kernel folds it).
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <numeric>
#include <string>
#include <vector>

#include "inference/dataset/dataset_file.h"
#include "inference/pointnet_spec.h"
#include "inference/weights_file.h"

using namespace echosight::seg;
using Mat = Eigen::MatrixXf;

namespace {

struct Layer {
  Mat w;  // out x in, batch norm folded
  Eigen::VectorXf b;
  bool relu = true;
};

std::uint32_t quantise(float v) {
  const float t = (v + 1.0f) * 512.0f;
  return t >= 1023.0f ? 1023u : (t > 0.0f ? static_cast<std::uint32_t>(t) : 0u);
}

std::uint64_t morton(const float* p) {
  std::uint64_t code = 0;
  for (int bit = 0; bit < 10; ++bit)
    for (int a = 0; a < 3; ++a)
      code |= std::uint64_t((quantise(p[a]) >> bit) & 1u) << (3 * bit + a);
  return code;
}

// Skilling's transform (AIP Conf. Proc. 707, 2004): the Hilbert index of a 3-D point on 10
// bits per axis.
std::uint64_t hilbert(const float* p) {
  std::uint32_t x[3] = {quantise(p[0]), quantise(p[1]), quantise(p[2])};
  for (std::uint32_t q = 1u << 9; q > 1; q >>= 1) {
    const std::uint32_t mask = q - 1;
    for (int i = 0; i < 3; ++i) {
      if (x[i] & q) {
        x[0] ^= mask;
      } else {
        const std::uint32_t t = (x[0] ^ x[i]) & mask;
        x[0] ^= t;
        x[i] ^= t;
      }
    }
  }
  for (int i = 1; i < 3; ++i) x[i] ^= x[i - 1];
  std::uint32_t t = 0;
  for (std::uint32_t q = 1u << 9; q > 1; q >>= 1)
    if (x[2] & q) t ^= q - 1;
  for (int i = 0; i < 3; ++i) x[i] ^= t;
  std::uint64_t h = 0;
  for (int bit = 9; bit >= 0; --bit)
    for (int i = 0; i < 3; ++i) h = (h << 1) | ((x[i] >> bit) & 1u);
  return h;
}

// Fraction of (depth, point) pairs in the union of each tile's non-zero depths.
double union_fraction(const Mat& x, const std::vector<int>& order, int tile) {
  const Eigen::Index n = x.cols(), k = x.rows();
  double kept = 0;
  for (Eigen::Index t = 0; t < n; t += tile) {
    const Eigen::Index end = std::min<Eigen::Index>(n, t + tile);
    for (Eigen::Index d = 0; d < k; ++d) {
      bool any = false;
      for (Eigen::Index j = t; j < end; ++j) any |= x(d, order[std::size_t(j)]) != 0.0f;
      if (any) kept += static_cast<double>(end - t);
    }
  }
  return kept / static_cast<double>(n * k);
}

struct Stats {
  int out = 0;
  double own = 0, sampler6 = 0, morton6 = 0, hilbert6 = 0, morton3 = 0;
  int clouds = 0;
};

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3 || std::strcmp(argv[1], "--help") == 0) {
    std::printf(
        "usage: echosight_seg_tile_density WEIGHTS SPLIT_FILE [CLOUDS]\n"
        "  WEIGHTS     a PointNet weight file (inference/weights/pointnet_seg_cpu.esw)\n"
        "  SPLIT_FILE  a dataset split (test.esseg of echosight-seg-dataset)\n"
        "  CLOUDS      how many of its clouds (default 36)\n");
    return argc < 3 ? 2 : 0;
  }
  const WeightLoad wl = read_weight_file(argv[1]);
  if (!wl.error.empty()) {
    std::fprintf(stderr, "echosight_seg_tile_density: %s\n", wl.error.c_str());
    return 1;
  }
  std::string error;
  const std::optional<PointNetSpec> spec = PointNetSpec::parse(wl.file.architecture, &error);
  if (!spec) {
    std::fprintf(stderr, "echosight_seg_tile_density: %s\n", error.c_str());
    return 1;
  }
  std::map<std::string, Layer> layers;
  for (const DenseLayer& d : spec->layers()) {
    const WeightTensor* w = wl.file.find(d.name + ".weight");
    const WeightTensor* b = wl.file.find(d.name + ".bias");
    if (!w || !b) {
      std::fprintf(stderr, "echosight_seg_tile_density: %s: no %s\n", argv[1], d.name.c_str());
      return 1;
    }
    Layer l;
    l.w = Eigen::Map<const Eigen::Matrix<float, -1, -1, Eigen::RowMajor>>(w->data.data(), d.out,
                                                                          d.in);
    l.b = Eigen::Map<const Eigen::VectorXf>(b->data.data(), d.out);
    l.relu = d.batch_norm_relu;
    if (d.batch_norm_relu) {
      const auto t = [&](const char* s) { return wl.file.find(d.name + s); };
      for (int r = 0; r < d.out; ++r) {
        const auto ri = std::size_t(r);
        const float s =
            t(".bn.weight")->data[ri] / std::sqrt(t(".bn.running_var")->data[ri] + kBatchNormEps);
        l.w.row(r) *= s;
        l.b[r] = s * (l.b[r] - t(".bn.running_mean")->data[ri]) + t(".bn.bias")->data[ri];
      }
    }
    layers[d.name] = l;
  }
  const DatasetRead ds = read_dataset(argv[2]);
  if (!ds.error.empty()) {
    std::fprintf(stderr, "echosight_seg_tile_density: %s\n", ds.error.c_str());
    return 1;
  }
  const std::size_t clouds = std::min<std::size_t>(
      ds.samples.size(), argc > 3 ? std::size_t(std::atoi(argv[3])) : std::size_t(36));
  std::vector<std::string> names;  // in evaluation order
  std::map<std::string, Stats> stats;
  for (std::size_t c = 0; c < clouds; ++c) {
    const DatasetSample& sample = ds.samples[c];
    const int n = static_cast<int>(sample.xyz.size() / 3);
    const Mat xyz = Eigen::Map<const Mat>(sample.xyz.data(), 3, n);
    std::vector<int> sampler(static_cast<std::size_t>(n)), by_morton, by_hilbert;
    std::iota(sampler.begin(), sampler.end(), 0);
    by_morton = by_hilbert = sampler;
    const auto sort_by = [&](std::vector<int>* order, std::uint64_t (*code)(const float*)) {
      std::vector<std::uint64_t> key(static_cast<std::size_t>(n));
      for (int i = 0; i < n; ++i) key[std::size_t(i)] = code(sample.xyz.data() + 3 * i);
      std::stable_sort(order->begin(), order->end(),
                       [&](int a, int b) { return key[std::size_t(a)] < key[std::size_t(b)]; });
    };
    sort_by(&by_morton, morton);
    sort_by(&by_hilbert, hilbert);
    // The input of layer `name` (a ReLU'd activation) goes into the statistics.
    const auto observe = [&](const std::string& name, const Mat& in, int out) {
      if (!stats.count(name)) names.push_back(name);
      Stats& s = stats[name];
      s.out = out;
      s.own += double((in.array() != 0.0f).count()) / double(in.size());
      s.sampler6 += union_fraction(in, sampler, 6);
      s.morton6 += union_fraction(in, by_morton, 6);
      s.hilbert6 += union_fraction(in, by_hilbert, 6);
      s.morton3 += union_fraction(in, by_morton, 3);
      ++s.clouds;
    };
    const auto apply = [&](const std::string& name, const Mat& in, bool relu_input) {
      const Layer& l = layers.at(name);
      if (relu_input) observe(name, in, static_cast<int>(l.w.rows()));
      Mat o = (l.w * in).colwise() + l.b;
      if (l.relu) o = o.cwiseMax(0.0f);
      return o;
    };
    Mat t = xyz;
    for (std::size_t i = 0; i < spec->tnet_conv.size(); ++i)
      t = apply("tnet.conv" + std::to_string(i), t, i > 0);
    Mat v = t.rowwise().maxCoeff();
    for (std::size_t i = 0; i < spec->tnet_fc.size(); ++i)
      v = apply("tnet.fc" + std::to_string(i), v, false);
    v = apply("tnet.out", v, false);
    Eigen::Matrix3f m = Eigen::Map<const Eigen::Matrix<float, 3, 3, Eigen::RowMajor>>(v.data());
    m += Eigen::Matrix3f::Identity();
    Mat x = m.transpose() * xyz;
    std::vector<Mat> local;
    for (std::size_t i = 0; i < spec->mlp1.size(); ++i)
      x = apply("mlp1." + std::to_string(i), x, i > 0);
    local.push_back(x);
    for (std::size_t i = 0; i < spec->mlp2.size(); ++i) {
      x = apply("mlp2." + std::to_string(i), x, true);
      if (static_cast<int>(i) < spec->skip) local.push_back(x);
    }
    Mat loc(spec->local_width(), n);
    Eigen::Index row = 0;
    for (const Mat& part : local) {
      loc.middleRows(row, part.rows()) = part;
      row += part.rows();
    }
    const Eigen::VectorXf g = x.rowwise().maxCoeff();
    const Layer& h0 = layers.at("head.0");
    observe("head.0 (local columns)", loc, static_cast<int>(h0.w.rows()));
    Mat h = ((h0.w.leftCols(loc.rows()) * loc).colwise() + (h0.w.rightCols(g.size()) * g + h0.b))
                .cwiseMax(0.0f);
    for (std::size_t i = 1; i < spec->head.size(); ++i)
      h = apply("head." + std::to_string(i), h, true);
    (void)apply("head.out", h, true);
  }
  std::printf("%zu clouds of %s, %s\n\n", clouds, argv[2], wl.file.architecture.c_str());
  std::printf(
      "| layer input | depth | per point | tile of 6, sampler's order | tile of 6, Morton | "
      "tile of 6, Hilbert | tile of 3, Morton |\n|---|---|---|---|---|---|---|\n");
  double dense = 0, left = 0;
  for (const std::string& name : names) {
    const Stats& s = stats.at(name);
    const double c = s.clouds;
    const int depth = name.rfind("head.0", 0) == 0 ? spec->local_width()
                                                   : static_cast<int>(layers.at(name).w.cols());
    std::printf("| %s | %d | %.3f | %.3f | %.3f | %.3f | %.3f |\n", name.c_str(), depth, s.own / c,
                s.sampler6 / c, s.morton6 / c, s.hilbert6 / c, s.morton3 / c);
    const double macs = 1024.0 * depth * s.out;
    dense += macs;
    left += macs * s.morton6 / c;
  }
  std::printf(
      "\nmultiply-adds per 1024-point cloud in these layers: %.1f M dense, %.1f M left in Morton "
      "tiles of 6 (x%.2f)\n",
      dense / 1e6, left / 1e6, dense / left);
  return 0;
}

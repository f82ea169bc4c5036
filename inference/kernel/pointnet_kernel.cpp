#include "inference/kernel/pointnet_kernel.h"

#include <algorithm>
#include <cmath>

namespace echosight::seg {

namespace {
int max_width(const PointNetSpec& s) {
  int m = 3;
  for (const auto& l : s.layers()) m = std::max({m, l.in, l.out});
  return m;
}
}  // namespace

PointNetKernel::PointNetKernel(const PointNetSpec& spec) : spec_(spec) {
  const int w = max_width(spec);
  buf_a_.assign(static_cast<std::size_t>(w) * kChunk, 0.0f);
  buf_b_.assign(static_cast<std::size_t>(w) * kChunk, 0.0f);
  local_.setZero(spec.local_width(), kPoints);
  pool_.setZero(w);
  fc_a_.setZero(w);
  fc_b_.setZero(w);
  head0_global_part_.setZero(spec.head.front());
  xyz_t_.setZero(3, kPoints);
  order_.assign(kPoints, 0);
  sorted_xyz_.assign(3 * std::size_t(kPoints), 0.0f);
  sorted_logits_.assign(std::size_t(kPoints) * static_cast<std::size_t>(spec.classes), 0.0f);
}

PointNetKernel::~PointNetKernel() = default;

std::unique_ptr<PointNetKernel> PointNetKernel::load(const WeightFile& wf, std::string* error,
                                                     PackedGemm::Isa isa) {
  const std::optional<PointNetSpec> spec = PointNetSpec::parse(wf.architecture, error);
  if (!spec) return nullptr;
  std::unique_ptr<PointNetKernel> k(new PointNetKernel(*spec));
  for (const DenseLayer& d : spec->layers()) {
    const std::int64_t o = d.out, i = d.in;
    const WeightTensor* w = expect_tensor(wf, d.name + ".weight", {o, i}, error);
    const WeightTensor* b = w ? expect_tensor(wf, d.name + ".bias", {o}, error) : nullptr;
    if (!b) return nullptr;
    Layer l;
    // Folded here, then packed: the kernel keeps only the packed copy.
    Eigen::MatrixXf fw =
        Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
            w->data.data(), o, i);
    l.b = Eigen::Map<const Eigen::VectorXf>(b->data.data(), o);
    l.relu = d.batch_norm_relu;
    if (d.batch_norm_relu) {
      const WeightTensor* g = expect_tensor(wf, d.name + ".bn.weight", {o}, error);
      const WeightTensor* be = g ? expect_tensor(wf, d.name + ".bn.bias", {o}, error) : nullptr;
      const WeightTensor* m =
          be ? expect_tensor(wf, d.name + ".bn.running_mean", {o}, error) : nullptr;
      const WeightTensor* v =
          m ? expect_tensor(wf, d.name + ".bn.running_var", {o}, error) : nullptr;
      if (!v) return nullptr;
      for (std::int64_t r = 0; r < o; ++r) {
        const auto ri = static_cast<std::size_t>(r);
        const float s = g->data[ri] / std::sqrt(v->data[ri] + kBatchNormEps);
        fw.row(r) *= s;
        l.b[r] = s * (l.b[r] - m->data[ri]) + be->data[ri];
      }
    }
    // A non-finite weight (a diverged training run passes the file's checksum) would turn
    // every logit into NaN, and zero-skipping's exactness rests on 0 x w being 0.
    if (!fw.allFinite() || !l.b.allFinite()) {
      if (error)
        *error =
            "layer '" + d.name + "' has a non-finite weight or bias (after folding its batch norm)";
      return nullptr;
    }
    const std::string& n = d.name;
    const bool head0 = n.rfind("head.", 0) == 0 && k->head_.empty();
    if (head0) {
      // head.0 runs as two products: its local columns per point, its global columns (which
      // follow them, column-major) once per cloud.
      const int lw = spec->local_width(), gw = spec->global_width();
      k->head0_local_gemm_ =
          std::make_unique<PackedGemm>(fw.data(), fw.rows(), fw.rows(), lw, kChunk, isa);
      k->head0_global_gemm_ = std::make_unique<PackedGemm>(fw.data() + fw.rows() * lw, fw.rows(),
                                                           fw.rows(), gw, 1, isa);
      k->head0_bias_ = l.b;
    } else {
      // The last T-Net and mlp2 layers feed max-pools: their products are reduced as the tiles
      // come out (PackedGemm::run_max_pool), never stored.
      const bool pooled = n == "tnet.conv" + std::to_string(spec->tnet_conv.size() - 1) ||
                          n == "mlp2." + std::to_string(spec->mlp2.size() - 1);
      l.gemm = std::make_unique<PackedGemm>(fw.data(), fw.rows(), fw.rows(), fw.cols(), kChunk, isa,
                                            0, pooled);
    }
    if (n.rfind("tnet.conv", 0) == 0)
      k->tnet_conv_.push_back(std::move(l));
    else if (n.rfind("tnet.fc", 0) == 0)
      k->tnet_fc_.push_back(std::move(l));
    else if (n == "tnet.out")
      k->tnet_out_ = std::move(l);
    else if (n.rfind("mlp1.", 0) == 0)
      k->mlp1_.push_back(std::move(l));
    else if (n.rfind("mlp2.", 0) == 0)
      k->mlp2_.push_back(std::move(l));
    else
      k->head_.push_back(std::move(l));
  }
  k->set_skip_zeros(true);
  return k;
}

void PointNetKernel::set_skip_zeros(bool on) {
  // Every per-point layer but the first of the T-Net and of mlp1 (whose input is xyz)
  // multiplies a ReLU'd activation.
  for (std::vector<Layer>* layers : {&tnet_conv_, &mlp1_, &mlp2_, &head_})
    for (std::size_t i = 0; i < layers->size(); ++i) {
      const bool reads_xyz = i == 0 && layers != &mlp2_ && layers != &head_;
      // head_[0] has no GEMM of its own (head0_local_gemm_ below).
      if (!reads_xyz && (*layers)[i].gemm) (*layers)[i].gemm->set_skip_zeros(on);
    }
  head0_local_gemm_->set_skip_zeros(on);
  skip_zeros_ = on;
}

void PointNetKernel::dense(PackedGemm& g, const float* bias, bool relu, const float* in, float* out,
                           int cols) noexcept {
  g.run(cols, in, g.depth(), out, g.rows(), /*accumulate=*/false, bias, relu);
}

void PointNetKernel::set_rotations(int rotations) {
  rotations_ = std::max(1, rotations);
  const std::size_t n = rotations_ > 1 ? std::size_t(kPoints) : 0;
  turned_xyz_.assign(3 * n, 0.0f);
  turned_logits_.assign(n * static_cast<std::size_t>(spec_.classes), 0.0f);
}

void PointNetKernel::run(const float* xyz, float* logits) noexcept {
  run_once(xyz, logits);
  if (rotations_ == 1) return;
  const std::size_t values = std::size_t(kPoints) * static_cast<std::size_t>(spec_.classes);
  for (int r = 1; r < rotations_; ++r) {
    const double a = 2.0 * 3.14159265358979323846 * r / rotations_;
    const float c = static_cast<float>(std::cos(a)), s = static_cast<float>(std::sin(a));
    for (int p = 0; p < kPoints; ++p) {
      const float x = xyz[3 * p], y = xyz[3 * p + 1];
      turned_xyz_[std::size_t(3 * p)] = c * x - s * y;
      turned_xyz_[std::size_t(3 * p + 1)] = s * x + c * y;
      turned_xyz_[std::size_t(3 * p + 2)] = xyz[3 * p + 2];
    }
    run_once(turned_xyz_.data(), turned_logits_.data());
    for (std::size_t i = 0; i < values; ++i) logits[i] += turned_logits_[i];
  }
  const float inv = 1.0f / static_cast<float>(rotations_);
  for (std::size_t i = 0; i < values; ++i) logits[i] *= inv;
}

namespace {
// The 10 low bits of v spread to every third bit (bit i to bit 3 i).
std::uint32_t spread_bits(std::uint32_t v) noexcept {
  v &= 0x3ffu;
  v = (v | (v << 16)) & 0x030000ffu;
  v = (v | (v << 8)) & 0x0300f00fu;
  v = (v | (v << 4)) & 0x030c30c3u;
  v = (v | (v << 2)) & 0x09249249u;
  return v;
}
// A normalised coordinate (about [-1, 1]) on 10 bits; out-of-range and NaN values are clamped.
std::uint32_t quantise(float v) noexcept {
  const float t = (v + 1.0f) * 512.0f;
  if (t >= 1023.0f) return 1023u;
  if (!(t > 0.0f)) return 0u;
  return static_cast<std::uint32_t>(t);
}
}  // namespace

void PointNetKernel::run_once(const float* xyz, float* logits) noexcept {
  // Points in Morton (z-order) order, so the six columns of a GEMM tile are neighbours in
  // space, whose ReLU patterns mostly agree: the depths at which all six are 0 are what the
  // zero-skipping GEMM saves (0.62 of the depths left in a tile against 0.97 in the sampler's
  // order, measured on the shipped model's test clouds). Every per-point output depends on
  // its own point only and a max-pool on none's order, so the logits are the same.
  for (int p = 0; p < kPoints; ++p) {
    const float* q = xyz + 3 * p;
    const std::uint64_t code = spread_bits(quantise(q[0])) | spread_bits(quantise(q[1])) << 1 |
                               spread_bits(quantise(q[2])) << 2;
    order_[std::size_t(p)] = code << 16 | static_cast<std::uint64_t>(p);
  }
  std::sort(order_.begin(), order_.end());
  for (int p = 0; p < kPoints; ++p) {
    const auto from = static_cast<std::size_t>(order_[std::size_t(p)] & 0xffffu);
    std::copy_n(xyz + 3 * from, 3, sorted_xyz_.data() + 3 * p);
  }
  run_sorted(sorted_xyz_.data(), sorted_logits_.data());
  const auto c = static_cast<std::size_t>(spec_.classes);
  for (int p = 0; p < kPoints; ++p) {
    const auto to = static_cast<std::size_t>(order_[std::size_t(p)] & 0xffffu);
    std::copy_n(sorted_logits_.data() + c * std::size_t(p), c, logits + c * to);
  }
}

void PointNetKernel::run_sorted(const float* xyz, float* logits) noexcept {
  float* a = buf_a_.data();
  float* b = buf_b_.data();

  // Input T-Net: shared MLP, max-pool (chunk by chunk), fully connected, 3x3 matrix.
  // Every pooled layer is ReLU'd, so its pool starts at 0 (max(0, max z) = max relu(z)).
  const int tg = spec_.tnet_conv.back();
  pool_.head(tg).setZero();
  for (int c0 = 0; c0 < kPoints; c0 += kChunk) {
    const float* in = xyz + 3 * c0;
    for (std::size_t i = 0; i + 1 < tnet_conv_.size(); ++i) {
      dense(*tnet_conv_[i].gemm, tnet_conv_[i].b.data(), true, in, a, kChunk);
      in = a;
      std::swap(a, b);
    }
    const Layer& last = tnet_conv_.back();
    last.gemm->run_max_pool(kChunk, in, last.gemm->depth(), last.b.data(), pool_.data());
  }
  const float* v = pool_.data();
  float* fa = fc_a_.data();
  float* fb = fc_b_.data();
  for (const Layer& l : tnet_fc_) {
    dense(*l.gemm, l.b.data(), true, v, fa, 1);
    v = fa;
    std::swap(fa, fb);
  }
  dense(*tnet_out_.gemm, tnet_out_.b.data(), false, v, fa, 1);
  // Torch's reshape of the 9-vector is row-major: T(i, j) = t[3i + j]; points are row vectors
  // multiplied on the right (x' = x T), i.e. columns p' = T^T p.
  Eigen::Matrix3f t = Eigen::Map<const Eigen::Matrix<float, 3, 3, Eigen::RowMajor>>(fa);
  t += Eigen::Matrix3f::Identity();
  xyz_t_.noalias() = t.transpose() * Eigen::Map<const Eigen::Matrix3Xf>(xyz, 3, kPoints);

  // mlp1 and the first spec_.skip mlp2 layers write their rows of the local feature (kept for
  // the head), the rest of mlp2 the scratch buffers; then the global max-pool.
  const int gw = spec_.global_width(), lw = spec_.local_width();
  pool_.head(gw).setZero();
  for (int c0 = 0; c0 < kPoints; c0 += kChunk) {
    float* local = local_.data() + static_cast<Eigen::Index>(lw) * c0;
    const float* in = xyz_t_.data() + 3 * c0;
    Eigen::Index ld_in = 3;
    int local_row = 0;
    const auto step = [&](const Layer& l, bool keep) {
      float* out = keep ? local + local_row : a;
      const Eigen::Index ld_out = keep ? lw : l.gemm->rows();
      l.gemm->run(kChunk, in, ld_in, out, ld_out, /*accumulate=*/false, l.b.data(), true);
      in = out;
      ld_in = ld_out;
      if (keep)
        local_row += static_cast<int>(l.gemm->rows());
      else
        std::swap(a, b);
    };
    for (std::size_t i = 0; i < mlp1_.size(); ++i) step(mlp1_[i], i + 1 == mlp1_.size());
    for (std::size_t i = 0; i + 1 < mlp2_.size(); ++i)
      step(mlp2_[i], static_cast<int>(i) < spec_.skip);
    const Layer& last = mlp2_.back();
    last.gemm->run_max_pool(kChunk, in, ld_in, last.b.data(), pool_.data());
  }

  // Head: the global part of the first layer once per cloud, then per point.
  head0_global_gemm_->run(1, pool_.data(), gw, head0_global_part_.data(), head0_global_part_.size(),
                          /*accumulate=*/false, head0_bias_.data());
  for (int c0 = 0; c0 < kPoints; c0 += kChunk) {
    const float* in = local_.data() + static_cast<Eigen::Index>(lw) * c0;
    dense(*head0_local_gemm_, head0_global_part_.data(), true, in, a, kChunk);
    in = a;
    std::swap(a, b);
    for (std::size_t i = 1; i < head_.size(); ++i) {
      float* out =
          (i + 1 == head_.size()) ? logits + static_cast<std::ptrdiff_t>(spec_.classes) * c0 : a;
      dense(*head_[i].gemm, head_[i].b.data(), head_[i].relu, in, out, kChunk);
      in = out;
      if (out == a) std::swap(a, b);
    }
  }
}

void PointNetKernel::labels(const float* logits, std::uint8_t* out) const noexcept {
  const int c = spec_.classes;
  for (int p = 0; p < kPoints; ++p) {
    const float* l = logits + static_cast<std::ptrdiff_t>(c) * p;
    out[p] = static_cast<std::uint8_t>(std::max_element(l, l + c) - l);
  }
}

}  // namespace echosight::seg

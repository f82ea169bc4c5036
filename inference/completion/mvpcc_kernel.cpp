#include "inference/completion/mvpcc_kernel.h"

#include <algorithm>
#include <array>
#include <cstring>
#include <vector>

#include "inference/completion/mvpcc_pixel_ops.h"
#include "inference/kernel/packed_gemm.h"

namespace echosight::completion {

// Named, not anonymous: Impl (declared in the header) holds these types.
namespace mvpcc_kernel_detail {

using Index = Eigen::Index;

// Activations are [view][row][col][channel] (the I/O layout), a layer's channels possibly a
// slot of a wider buffer holding a concatenation: pixel p of view v at
// data + (v * pixels + p) * stride + offset.
struct Slot {
  float* data = nullptr;
  Index stride = 0;
};

// conv k x k stride s pad p as GEMM: w is cout x (k k cin) with column (ky k + kx) cin + ci, so
// one patch row of an image is k runs of cin floats (one when the slot is the whole pixel).
struct Conv {
  int cin = 0, cout = 0, k = 0, stride = 1, pad = 0, in_size = 0, out_size = 0;
  Index chunk_rows = 0;  // output rows (all views counted) per im2col chunk
  Eigen::MatrixXf w;     // until packed into gemm (the output conv's: until out_w)
  Eigen::VectorXf b;
  std::unique_ptr<PackedGemm> gemm;
};

// Transposed conv 4x4 stride 2 pad 1 as GEMM + gather: columns = w * x per input pixel,
// w is 16 cout x cin with row (ky 4 + kx) cout + co; output (oy, ox) then sums the (up to
// four) taps with oy = 2 iy - 1 + ky, ox = 2 ix - 1 + kx. Its bias is not applied: instance
// norm follows, and subtracting the per-channel mean cancels any per-channel constant.
// Every block but dec0 runs instead as four implicit GEMMs, one per output parity (py, px):
// output (2 m + py, 2 n + px) = sum over the 2 x 2 taps of that parity of w_tap times input
// pixel (iy, ix), i.e. cout x 4 cin weights times the four input pixels' channels gathered
// per column (PackedGemm::run_gathered). Why: the tap products of the GEMM + gather form are
// 16 cout floats an input pixel, written and read back once each, at the full resolution's
// layers more memory traffic than arithmetic; here each output is stored once.
struct Deconv {
  int cin = 0, cout = 0, in_size = 0;
  int depth = 0;         // input channels read from the input buffer (dec0: bottleneck only)
  Index chunk_rows = 0;  // input rows (all views counted) per chunk (the tap ring: dec0)
  Eigen::MatrixXf w;     // until packed into gemm / parity
  std::unique_ptr<PackedGemm> gemm;                   // dec0: 16 cout x depth tap products
  std::array<std::unique_ptr<PackedGemm>, 4> parity;  // the others: cout x 4 cin, py 2 + px
};

// Taps of an output parity along one axis: output 2 m + p reads input m + kInputStep[p][a]
// through kernel row / column kTap[p][a], a = 0, 1.
constexpr int kTap[2][2] = {{1, 3}, {2, 0}};
constexpr int kInputStep[2][2] = {{0, -1}, {0, 1}};

struct Norm {
  Eigen::ArrayXf gamma, beta;
};

bool load_norm(const seg::WeightFile& f, const std::string& name, int c, Norm* n,
               std::string* error) {
  const seg::WeightTensor* g = seg::expect_tensor(f, name + ".weight", {c}, error);
  const seg::WeightTensor* b = g ? seg::expect_tensor(f, name + ".bias", {c}, error) : nullptr;
  if (!b) return false;
  n->gamma = Eigen::Map<const Eigen::ArrayXf>(g->data.data(), c);
  n->beta = Eigen::Map<const Eigen::ArrayXf>(b->data.data(), c);
  return true;
}

bool load_conv(const seg::WeightFile& f, const std::string& name, int cin, int cout, int k, Conv* c,
               std::string* error) {
  const seg::WeightTensor* w = seg::expect_tensor(f, name + ".weight", {cout, cin, k, k}, error);
  const seg::WeightTensor* b = w ? seg::expect_tensor(f, name + ".bias", {cout}, error) : nullptr;
  if (!b) return false;
  c->cin = cin;
  c->cout = cout;
  c->k = k;
  c->w.resize(cout, Index(k) * k * cin);
  for (int o = 0; o < cout; ++o)
    for (int i = 0; i < cin; ++i)
      for (int y = 0; y < k; ++y)
        for (int x = 0; x < k; ++x)
          c->w(o, (Index(y) * k + x) * cin + i) =
              w->data[((std::size_t(o) * cin + i) * k + y) * k + x];
  c->b = Eigen::Map<const Eigen::VectorXf>(b->data.data(), cout);
  return true;
}

bool load_deconv(const seg::WeightFile& f, const std::string& name, int cin, int cout, Deconv* d,
                 std::string* error) {
  const seg::WeightTensor* w = seg::expect_tensor(f, name + ".weight", {cin, cout, 4, 4}, error);
  if (!w || !seg::expect_tensor(f, name + ".bias", {cout}, error)) return false;
  d->cin = cin;
  d->cout = cout;
  d->w.resize(Index(16) * cout, cin);
  for (int i = 0; i < cin; ++i)
    for (int o = 0; o < cout; ++o)
      for (int t = 0; t < 16; ++t)
        d->w(Index(t) * cout + o, i) = w->data[(std::size_t(i) * cout + o) * 16 + t];
  return true;
}

// n floats from src to dst, in 4-float packets and a scalar tail.
// Why not memcpy: im2col copies runs of 12 to 128 floats, tens of thousands a call, where a
// libc call's set-up costs about as much as the copy.
inline void copy_floats(float* dst, const float* src, Index n) noexcept {
  using A4 = Eigen::Array4f;
  Index i = 0;
  for (; i + 4 <= n; i += 4) Eigen::Map<A4>(dst + i) = Eigen::Map<const A4>(src + i);
  for (; i < n; ++i) dst[i] = src[i];
}

// Columns for output rows [g0, g1) of all views stacked (row g: view g / out_size), one
// column of k k cin floats per output pixel, zero where the patch leaves the image.
void im2col(const Conv& c, const float* src, Index src_stride, Index g0, Index g1,
            float* cols) noexcept {
  const int H = c.in_size, W = c.in_size, Ho = c.out_size, cin = c.cin, k = c.k;
  const Index run = Index(k) * cin;
  const bool whole_pixel = src_stride == cin;
  float* col = cols;
  for (Index g = g0; g < g1; ++g) {
    const Index v = g / Ho;
    const int oy = int(g % Ho);
    const float* view = src + v * H * W * src_stride;
    for (int ox = 0; ox < Ho; ++ox) {
      const int ix0 = ox * c.stride - c.pad;
      for (int ky = 0; ky < k; ++ky, col += run) {
        const int iy = oy * c.stride - c.pad + ky;
        if (iy < 0 || iy >= H) {
          std::fill(col, col + run, 0.0f);
          continue;
        }
        const float* row = view + Index(iy) * W * src_stride;
        if (whole_pixel && ix0 >= 0 && ix0 + k <= W) {
          copy_floats(col, row + Index(ix0) * cin, run);
          continue;
        }
        for (int kx = 0; kx < k; ++kx) {
          const int ix = ix0 + kx;
          float* dst = col + Index(kx) * cin;
          if (ix < 0 || ix >= W)
            std::fill(dst, dst + cin, 0.0f);
          else
            copy_floats(dst, row + Index(ix) * src_stride, cin);
        }
      }
    }
  }
}

// Per-input-pixel tap products (m floats a pixel: weights times the pixel's channels) of the
// input rows of all views stacked, kept in a ring of `cap` rows. An output row's gather reads
// the input rows one above and one below at most, so rows are produced in order, each once,
// and dropped once two rows behind.
struct TapRing {
  float* base = nullptr;
  Index m = 0, width = 0, cap = 0, produced = 0;
  const float* row(Index g) const noexcept { return base + (g % cap) * m * width; }
};

}  // namespace mvpcc_kernel_detail

struct MvpccKernel::Impl {
  using Index = Eigen::Index;
  using Slot = mvpcc_kernel_detail::Slot;
  using Conv = mvpcc_kernel_detail::Conv;
  using Deconv = mvpcc_kernel_detail::Deconv;
  using Norm = mvpcc_kernel_detail::Norm;
  using TapRing = mvpcc_kernel_detail::TapRing;
  static constexpr float kInstanceNormEps = 1e-5f;  // torch InstanceNorm2d's default
  static constexpr float kLeakySlope = 0.2f;
  // Floats of one im2col chunk or tap ring: sized for L2, so the GEMM reads its B (and the
  // gather its taps) from cache, not memory.
  static constexpr Index kChunkFloats = Index(1) << 16;

  MvpccSpec spec;
  PackedGemm::Isa isa = PackedGemm::Isa::kBest;
  MvpccPixelOps ops = MvpccPixelOps::portable();
  std::vector<Conv> enc;
  std::vector<Norm> enc_norm;  // [0] loaded (the file has it) but unused, as in forward()
  Eigen::MatrixXf fuse_w;      // cb x views cb, column v cb + c: view v's bottleneck channel c
  std::vector<std::unique_ptr<PackedGemm>> fuse_gemm;  // one per view's block of fuse_w
  std::unique_ptr<PackedGemm> fused_taps_gemm;
  Norm fuse_norm;
  std::vector<Deconv> dec;
  std::vector<Norm> dec_norm;
  // The 3x3 output conv directly (ops.conv3x3_rgb_row): as a GEMM its 3 output channels
  // would leave most of the micro-kernel's rows idle. out_w: row-major 3 x 9 cin, element
  // (co, (ky 3 + kx) cin + ci).
  Conv out;
  Eigen::VectorXf out_w;
  Eigen::VectorXf zero_row;  // padding: a row of `top`, a pixel of any decoder input; zeros
  std::vector<const float*>
      runs;  // deconv_by_parity's gathered columns: 4 per input pixel of a row

  // Activations. cat[i] at encoder level i's scale: [decoder output, encoder skip] (2 width(i)
  // channels), the bottleneck level holding the encoder output alone: the fusion's half of
  // dec0's input is the same for every view, so its tap products are computed once
  // (fused_taps) instead of being broadcast and multiplied per view.
  std::vector<Eigen::VectorXf> cat;
  Eigen::VectorXf top;         // dec's last output: views x S x S x base
  Eigen::VectorXf fused;       // cb x bottleneck pixels
  Eigen::VectorXf fused_taps;  // dec0's tap products of the fused half: 16 cout0 x pixels
  Eigen::VectorXf cols;        // im2col columns / the tap ring (the largest chunk)
  // Instance-norm statistics: per view and channel sums in double (float partials over a few
  // hundred pixels), and the folded affine.
  Eigen::ArrayXXd sum, sumsq;
  Eigen::ArrayXf part_sum, part_sumsq, scale, offset;

  int level_size(int i) const noexcept { return spec.size >> (i + 1); }
  int cat_channels(int i) const noexcept {
    return i == spec.depth - 1 ? spec.width(i) : 2 * spec.width(i);
  }
  Index level_pixels(int i) const noexcept { return Index(level_size(i)) * level_size(i); }

  void allocate();
  void conv(const Conv& c, const float* src, Index src_stride, Slot dst) noexcept;
  void produce(TapRing* ring, Index hi, PackedGemm& gemm, const float* src,
               const float* init) noexcept;
  void deconv(const Deconv& d, const float* src, Slot dst, const float* init) noexcept;
  void gather(const Deconv& d, const TapRing& ring, Index g0, Index g1, Slot dst) noexcept;
  void deconv_by_parity(const Deconv& d, const float* src, Slot dst) noexcept;
  void accumulate(Slot x, Index pixels, int c, int v) noexcept;
  void normalise(Slot x, Index pixels, int c, int v, const Norm& n, float slope) noexcept;
  void output(const float* in, float* out) noexcept;
  void run(const float* in, float* out) noexcept;
};

void MvpccKernel::Impl::allocate() {
  const MvpccSpec& s = spec;
  const int L = s.depth, V = s.views, cb = s.width(L - 1);
  Index cols_floats = 0;
  int max_channels = 3;
  for (int i = 0; i < L; ++i) {
    Conv& c = enc[std::size_t(i)];
    c.stride = 2;
    c.pad = 1;
    c.in_size = i == 0 ? s.size : level_size(i - 1);
    c.out_size = level_size(i);
    const Index K = Index(16) * c.cin;
    c.chunk_rows = std::clamp<Index>(kChunkFloats / (K * c.out_size), 1, Index(V) * c.out_size);
    cols_floats = std::max(cols_floats, K * c.chunk_rows * c.out_size);
    c.gemm =
        std::make_unique<PackedGemm>(c.w.data(), c.cout, c.cout, K, c.chunk_rows * c.out_size, isa);
    c.w = Eigen::MatrixXf();  // the GEMM holds its own (packed) copy
    cat.emplace_back(Eigen::VectorXf::Zero(V * level_pixels(i) * cat_channels(i)));
    max_channels = std::max(max_channels, c.cout);
  }
  const Index pb = level_pixels(L - 1);
  for (int v = 0; v < V; ++v)
    fuse_gemm.push_back(
        std::make_unique<PackedGemm>(fuse_w.data() + Index(v) * cb * cb, cb, cb, cb, pb, isa));
  fused.setZero(cb * pb);
  // A chunk of r input rows needs the row either side: a ring of r + 2 rows.
  auto ring_rows = [&](Index row_floats, Index rows) {
    return std::clamp<Index>(kChunkFloats / row_floats - 2, 1, rows);
  };
  Index max_cin = 0, max_width = 0;
  for (int j = 0; j < L; ++j) {
    Deconv& d = dec[std::size_t(j)];
    d.in_size = level_size(L - 1 - j);
    d.depth = j == 0 ? cb : d.cin;
    max_channels = std::max(max_channels, d.cout);
    if (j == 0) {
      const Index row_floats = Index(16) * d.cout * d.in_size;
      d.chunk_rows = ring_rows(row_floats, Index(V) * d.in_size);
      cols_floats = std::max(cols_floats, (d.chunk_rows + 2) * row_floats);
      d.gemm = std::make_unique<PackedGemm>(d.w.data(), Index(16) * d.cout, Index(16) * d.cout,
                                            d.depth, (d.chunk_rows + 2) * d.in_size, isa);
      continue;  // dec0's fused half is packed below
    }
    Eigen::MatrixXf a(d.cout, Index(4) * d.cin);
    for (int py = 0; py < 2; ++py)
      for (int px = 0; px < 2; ++px) {
        for (int ay = 0; ay < 2; ++ay)
          for (int ax = 0; ax < 2; ++ax) {
            const int tap =
                mvpcc_kernel_detail::kTap[py][ay] * 4 + mvpcc_kernel_detail::kTap[px][ax];
            a.middleCols(Index(ay * 2 + ax) * d.cin, d.cin) =
                d.w.middleRows(Index(tap) * d.cout, d.cout);
          }
        d.parity[std::size_t(py * 2 + px)] = std::make_unique<PackedGemm>(
            a.data(), d.cout, d.cout, a.cols(), d.in_size, isa, d.in_size);
      }
    d.w = Eigen::MatrixXf();  // as above
    max_cin = std::max<Index>(max_cin, d.cin);
    max_width = std::max<Index>(max_width, d.in_size);
  }
  runs.assign(std::size_t(4 * max_width), nullptr);
  fused_taps.setZero(Index(16) * dec[0].cout * pb);
  const Index m0 = Index(16) * dec[0].cout;
  fused_taps_gemm = std::make_unique<PackedGemm>(dec[0].w.data() + cb * m0, m0, m0, cb, pb, isa);
  dec[0].w = Eigen::MatrixXf();
  top.setZero(Index(V) * s.size * s.size * s.base);
  out_w.resize(out.w.size());
  Eigen::Map<Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
      out_w.data(), out.w.rows(), out.w.cols()) = out.w;
  out.w = Eigen::MatrixXf();
  zero_row.setZero(std::max(Index(s.size) * out.cin, max_cin));
  cols.setZero(cols_floats);
  sum.setZero(max_channels, V);
  sumsq.setZero(max_channels, V);
  part_sum.setZero(max_channels);
  part_sumsq.setZero(max_channels);
  scale.setZero(max_channels);
  offset.setZero(max_channels);
}

// dst (cout channels of every view's out_size^2 pixels) = conv(src) without its bias (instance
// norm cancels it; enc0 adds it with its activation).
void MvpccKernel::Impl::conv(const Conv& c, const float* src, Index src_stride, Slot dst) noexcept {
  const Index rows = Index(spec.views) * c.out_size, K = Index(c.k) * c.k * c.cin;
  for (Index g0 = 0; g0 < rows; g0 += c.chunk_rows) {
    const Index g1 = std::min(rows, g0 + c.chunk_rows), n = (g1 - g0) * c.out_size;
    im2col(c, src, src_stride, g0, g1, cols.data());
    c.gemm->run(n, cols.data(), K, dst.data + g0 * c.out_size * dst.stride, dst.stride, false);
  }
}

// Tap products of input rows [ring->produced, hi) into the ring: gemm's weights (m x depth)
// times each pixel's channels (src: every view's rows, `depth` channels a pixel), added to
// init's rows (one view's worth, the same for every view) when given.
void MvpccKernel::Impl::produce(TapRing* ring, Index hi, PackedGemm& gemm, const float* src,
                                const float* init) noexcept {
  const Index row_floats = ring->m * ring->width, view_rows = ring->width;  // square images
  while (ring->produced < hi) {
    const Index a = ring->produced, b = std::min(hi, a + ring->cap - a % ring->cap);
    float* res = ring->base + (a % ring->cap) * row_floats;
    if (init)
      for (Index g = a; g < b; ++g)
        std::memcpy(res + (g - a) * row_floats, init + (g % view_rows) * row_floats,
                    sizeof(float) * std::size_t(row_floats));
    const Index depth = gemm.depth();
    gemm.run((b - a) * ring->width, src + a * ring->width * depth, depth, res, ring->m,
             init != nullptr);
    ring->produced = b;
  }
}

// dst = deconv(src) for every view, with the instance-norm sums accumulated. src: the whole
// input buffer, d.depth channels a pixel. init: one view's tap products to start from instead
// of zero (dec0: the fused half's, the same for every view), or nullptr.
void MvpccKernel::Impl::deconv(const Deconv& d, const float* src, Slot dst,
                               const float* init) noexcept {
  const Index rows = Index(spec.views) * d.in_size;
  sum.leftCols(spec.views).setZero();
  sumsq.leftCols(spec.views).setZero();
  TapRing ring{cols.data(), Index(16) * d.cout, d.in_size, d.chunk_rows + 2, 0};
  for (Index g0 = 0; g0 < rows; g0 += d.chunk_rows) {
    const Index g1 = std::min(rows, g0 + d.chunk_rows);
    produce(&ring, std::min(rows, g1 + 1), *d.gemm, src, init);
    gather(d, ring, g0, g1, dst);
  }
}

// Output rows 2 g and 2 g + 1 of every input row g in [g0, g1) (all views stacked) from the
// ring's tap products, with the per-view instance-norm sums.
void MvpccKernel::Impl::gather(const Deconv& d, const TapRing& ring, Index g0, Index g1,
                               Slot dst) noexcept {
  const int H = d.in_size, W = d.in_size, c = d.cout;
  auto s = part_sum.head(c);
  auto q = part_sumsq.head(c);
  for (Index g = g0; g < g1; ++g) {
    const Index v = g / H;
    const int m = int(g % H);
    for (int py = 0; py < 2; ++py) {
      // Taps along y: oy = 2 m + py = 2 iy - 1 + ky.
      const float* rows[2];
      int ky[2], ny = 0;
      const int cand_ky[2] = {py == 0 ? 1 : 0, py == 0 ? 3 : 2};
      const int cand_iy[2] = {py == 0 ? m : m + 1, py == 0 ? m - 1 : m};
      for (int t = 0; t < 2; ++t)
        if (cand_iy[t] >= 0 && cand_iy[t] < H) {
          ky[ny] = cand_ky[t];
          rows[ny++] = ring.row(v * H + cand_iy[t]);
        }
      float* drow = dst.data + ((v * 2 * H + 2 * m + py) * 2 * W) * dst.stride;
      s.setZero();
      q.setZero();
      ops.deconv_row(rows, ky, ny, W, c, drow, dst.stride, s.data(), q.data());
      sum.col(v).head(c) += s.cast<double>();
      sumsq.col(v).head(c) += q.cast<double>();
    }
  }
}

// dst = deconv(src) for every view (blocks after dec0; no instance-norm sums). src: the whole
// input buffer, d.cin channels a pixel.
void MvpccKernel::Impl::deconv_by_parity(const Deconv& d, const float* src, Slot dst) noexcept {
  const int H = d.in_size, W = d.in_size;
  const Index cin = d.cin;
  for (Index g = 0; g < Index(spec.views) * H; ++g) {
    const Index v = g / H;
    const int m = int(g % H);
    for (int py = 0; py < 2; ++py)
      for (int px = 0; px < 2; ++px) {
        for (int n = 0; n < W; ++n)
          for (int ay = 0; ay < 2; ++ay) {
            const int iy = m + mvpcc_kernel_detail::kInputStep[py][ay];
            for (int ax = 0; ax < 2; ++ax) {
              const int ix = n + mvpcc_kernel_detail::kInputStep[px][ax];
              runs[std::size_t(n * 4 + ay * 2 + ax)] = iy >= 0 && iy < H && ix >= 0 && ix < W
                                                           ? src + ((v * H + iy) * W + ix) * cin
                                                           : zero_row.data();
            }
          }
        float* c = dst.data + ((v * 2 * H + 2 * m + py) * 2 * W + px) * dst.stride;
        d.parity[std::size_t(py * 2 + px)]->run_gathered(W, runs.data(), 4, c, 2 * dst.stride);
      }
  }
}

// sum / sumsq column v = the per-channel sums over view v's pixels of x.
void MvpccKernel::Impl::accumulate(Slot x, Index pixels, int c, int v) noexcept {
  auto s = part_sum.head(c);
  auto q = part_sumsq.head(c);
  sum.col(v).head(c).setZero();
  sumsq.col(v).head(c).setZero();
  const float* p = x.data + Index(v) * pixels * x.stride;
  constexpr Index kPart = 256;  // float partials, double totals
  for (Index p0 = 0; p0 < pixels; p0 += kPart) {
    s.setZero();
    q.setZero();
    ops.add_moments(p + p0 * x.stride, std::min(kPart, pixels - p0), x.stride, c, s.data(),
                    q.data());
    sum.col(v).head(c) += s.cast<double>();
    sumsq.col(v).head(c) += q.cast<double>();
  }
}

// View v of x = act(instance_norm(x)) from the sums, act(y) = max(y, slope y) (slope 0: ReLU).
void MvpccKernel::Impl::normalise(Slot x, Index pixels, int c, int v, const Norm& n,
                                  float slope) noexcept {
  const auto mean = sum.col(v).head(c) / double(pixels);
  const auto var = (sumsq.col(v).head(c) / double(pixels) - mean.square()).max(0.0);
  auto sc = scale.head(c);
  auto of = offset.head(c);
  sc = n.gamma * (var + double(kInstanceNormEps)).rsqrt().cast<float>();
  of = n.beta - mean.cast<float>() * sc;
  float* p = x.data + Index(v) * pixels * x.stride;
  ops.affine_act(p, pixels, x.stride, sc.data(), of.data(), slope, c);
}

// The output conv 3x3 pad 1 and the sigmoid, from `top` into out in the I/O layout.
void MvpccKernel::Impl::output(const float* in, float* out_views) noexcept {
  const int S = spec.size, cin = out.cin;
  const Index rows = Index(spec.views) * S, row_floats = Index(S) * cin;
  for (Index g = 0; g < rows; ++g) {
    const Index v = g / S;
    const int oy = int(g % S);
    const float* in_rows[3];
    for (int ky = 0; ky < 3; ++ky) {
      const int iy = oy + ky - 1;
      in_rows[ky] = iy >= 0 && iy < S ? in + (v * S + iy) * row_floats : zero_row.data();
    }
    // Pre-activations first, the sigmoid then over the whole row in one vectorised pass.
    float* o = out_views + g * S * 3;
    ops.conv3x3_rgb_row(in_rows, S, cin, out_w.data(), out.b.data(), o);
    ops.sigmoid(o, Index(S) * 3);
  }
}

void MvpccKernel::Impl::run(const float* in, float* out_views) noexcept {
  const int L = spec.depth, V = spec.views, cb = spec.width(L - 1);
  // Encoder: level i writes its slot of cat[i] (after the decoder's half, except the
  // bottleneck) and reads level i - 1's.
  for (int i = 0; i < L; ++i) {
    const Conv& c = enc[std::size_t(i)];
    const int off = i == L - 1 ? 0 : spec.width(i);
    const Slot dst{cat[std::size_t(i)].data() + off, cat_channels(i)};
    const Index pixels = level_pixels(i);
    if (i == 0) {
      conv(c, in, 3, dst);
      scale.head(c.cout).setOnes();
      offset.head(c.cout) = c.b.array();
      ops.affine_act(dst.data, V * pixels, dst.stride, scale.data(), offset.data(), kLeakySlope,
                     c.cout);
    } else {
      conv(c, cat[std::size_t(i - 1)].data() + spec.width(i - 1), cat_channels(i - 1), dst);
      for (int v = 0; v < V; ++v) {
        accumulate(dst, pixels, c.cout, v);
        normalise(dst, pixels, c.cout, v, enc_norm[std::size_t(i)], kLeakySlope);
      }
    }
  }
  // Fusion: conv 1x1 over the views' bottlenecks concatenated view-major.
  const Index pb = level_pixels(L - 1);
  for (int v = 0; v < V; ++v)
    fuse_gemm[std::size_t(v)]->run(pb, cat[std::size_t(L - 1)].data() + v * pb * cb, cb,
                                   fused.data(), cb, v > 0);
  accumulate({fused.data(), cb}, pb, cb, 0);
  normalise({fused.data(), cb}, pb, cb, 0, fuse_norm, 0.0f);
  fused_taps_gemm->run(pb, fused.data(), cb, fused_taps.data(), Index(16) * dec[0].cout, false);
  // Decoder: block j reads cat[L - 1 - j] whole and writes the decoder half of the next
  // finer level's cat (or top).
  for (int j = 0; j < L; ++j) {
    const Deconv& d = dec[std::size_t(j)];
    const int level = L - 2 - j;
    const Slot dst = level >= 0 ? Slot{cat[std::size_t(level)].data(), cat_channels(level)}
                                : Slot{top.data(), spec.base};
    const Index pixels = Index(4) * d.in_size * d.in_size;
    if (j == 0) {
      deconv(d, cat[std::size_t(L - 1)].data(), dst, fused_taps.data());
    } else {
      deconv_by_parity(d, cat[std::size_t(L - 1 - j)].data(), dst);
      for (int v = 0; v < V; ++v) accumulate(dst, pixels, d.cout, v);
    }
    for (int v = 0; v < V; ++v) normalise(dst, pixels, d.cout, v, dec_norm[std::size_t(j)], 0.0f);
  }
  output(top.data(), out_views);
}

MvpccKernel::MvpccKernel(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
MvpccKernel::~MvpccKernel() = default;

std::unique_ptr<MvpccKernel> MvpccKernel::load(const seg::WeightFile& f, std::string* error,
                                               PackedGemm::Isa isa) {
  auto k = std::make_unique<Impl>();
  k->isa = isa;
  k->ops = isa == PackedGemm::Isa::kBest ? MvpccPixelOps::best() : MvpccPixelOps::portable();
  if (!MvpccSpec::parse(f.architecture, &k->spec, error)) return nullptr;
  const MvpccSpec& s = k->spec;
  const int L = s.depth, cb = s.width(L - 1);
  k->enc.resize(std::size_t(L));
  k->enc_norm.resize(std::size_t(L));
  int in = 3;
  for (int i = 0; i < L; ++i) {
    const std::string name = "enc" + std::to_string(i);
    if (!load_conv(f, name, in, s.width(i), 4, &k->enc[std::size_t(i)], error) ||
        !load_norm(f, name + "_norm", s.width(i), &k->enc_norm[std::size_t(i)], error))
      return nullptr;
    in = s.width(i);
  }
  const seg::WeightTensor* fw =
      seg::expect_tensor(f, "fuse.weight", {cb, s.views * cb, 1, 1}, error);
  if (!fw || !seg::expect_tensor(f, "fuse.bias", {cb}, error) ||
      !load_norm(f, "fuse_norm", cb, &k->fuse_norm, error))
    return nullptr;
  // Row-major cb x (views cb) in the file; column-major here. The fusion's bias is cancelled
  // by its instance norm.
  k->fuse_w =
      Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
          fw->data.data(), cb, Eigen::Index(s.views) * cb);
  k->dec.resize(std::size_t(L));
  k->dec_norm.resize(std::size_t(L));
  int prev = 2 * cb;
  for (int j = 0; j < L; ++j) {
    const int level = L - 2 - j;
    const int out = level >= 0 ? s.width(level) : s.base;
    const std::string name = "dec" + std::to_string(j);
    if (!load_deconv(f, name, prev, out, &k->dec[std::size_t(j)], error) ||
        !load_norm(f, name + "_norm", out, &k->dec_norm[std::size_t(j)], error))
      return nullptr;
    prev = level >= 0 ? out + s.width(level) : out;
  }
  if (!load_conv(f, "out", prev, 3, 3, &k->out, error)) return nullptr;
  k->allocate();
  return std::unique_ptr<MvpccKernel>(new MvpccKernel(std::move(k)));
}

void MvpccKernel::run(const float* in, float* out) noexcept { impl_->run(in, out); }

const MvpccSpec& MvpccKernel::spec() const noexcept { return impl_->spec; }

bool MvpccKernel::uses_avx2() const noexcept { return impl_->enc.front().gemm->uses_avx2(); }

std::size_t MvpccKernel::values_per_call() const noexcept {
  const MvpccSpec& s = impl_->spec;
  return std::size_t(s.views) * std::size_t(s.size) * std::size_t(s.size) * 3;
}

}  // namespace echosight::completion

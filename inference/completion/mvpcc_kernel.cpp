#include "completion/mvpcc_kernel.h"

#include <algorithm>
#include <cstring>
#include <vector>

#include "kernel/packed_gemm.h"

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
  Eigen::MatrixXf w;     // until packed into gemm (the output conv's: until out_taps)
  Eigen::VectorXf b;
  std::unique_ptr<PackedGemm> gemm;
};

// Transposed conv 4x4 stride 2 pad 1 as GEMM + gather: columns = w * x per input pixel,
// w is 16 cout x cin with row (ky 4 + kx) cout + co; output (oy, ox) then sums the (up to
// four) taps with oy = 2 iy - 1 + ky, ox = 2 ix - 1 + kx. Its bias is not applied: instance
// norm follows, and subtracting the per-channel mean cancels any per-channel constant.
struct Deconv {
  int cin = 0, cout = 0, in_size = 0;
  int depth = 0;         // input channels read from the input buffer (dec0: bottleneck only)
  Index chunk_rows = 0;  // input rows (all views counted) per chunk
  Eigen::MatrixXf w;     // until packed into gemm
  std::unique_ptr<PackedGemm> gemm;
};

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
          std::memcpy(col, row + Index(ix0) * cin, sizeof(float) * std::size_t(run));
          continue;
        }
        for (int kx = 0; kx < k; ++kx) {
          const int ix = ix0 + kx;
          float* dst = col + Index(kx) * cin;
          if (ix < 0 || ix >= W)
            std::fill(dst, dst + cin, 0.0f);
          else
            std::memcpy(dst, row + Index(ix) * src_stride, sizeof(float) * std::size_t(cin));
        }
      }
    }
  }
}

// The per-pixel channel loops below in blocks of 4 (fixed-size Eigen arrays: fully inlined,
// one SSE packet each) with a scalar tail: a dynamic-size Map per pixel costs more in loop
// set-up than its 16 to 64 channels take to compute.
using A4 = Eigen::Array4f;
using Map4 = Eigen::Map<A4>;
using CMap4 = Eigen::Map<const A4>;

// out = sum of the NT tap vectors t[.] (c floats each); s += out, q += out^2.
template <int NT>
inline void sum_taps(const float* const* t, int c, float* out, float* s, float* q) noexcept {
  int i = 0;
  for (; i + 4 <= c; i += 4) {
    A4 v = CMap4(t[0] + i);
    for (int k = 1; k < NT; ++k) v += CMap4(t[k] + i);
    Map4(out + i) = v;
    Map4(s + i) += v;
    Map4(q + i) += v * v;
  }
  for (; i < c; ++i) {
    float v = t[0][i];
    for (int k = 1; k < NT; ++k) v += t[k][i];
    out[i] = v;
    s[i] += v;
    q[i] += v * v;
  }
}

// x = max(y, slope y), y = x scale + offset (c floats).
inline void affine_act(float* x, const float* scale, const float* offset, float slope,
                       int c) noexcept {
  int i = 0;
  for (; i + 4 <= c; i += 4) {
    Map4 v(x + i);
    const A4 y = v * CMap4(scale + i) + CMap4(offset + i);
    v = y.max(slope * y);
  }
  for (; i < c; ++i) {
    const float y = x[i] * scale[i] + offset[i];
    x[i] = std::max(y, slope * y);
  }
}

// s += x, q += x^2 (c floats).
inline void add_moments(const float* x, int c, float* s, float* q) noexcept {
  int i = 0;
  for (; i + 4 <= c; i += 4) {
    const A4 v = CMap4(x + i);
    Map4(s + i) += v;
    Map4(q + i) += v * v;
  }
  for (; i < c; ++i) {
    s[i] += x[i];
    q[i] += x[i] * x[i];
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
  std::vector<Conv> enc;
  std::vector<Norm> enc_norm;  // [0] loaded (the file has it) but unused, as in forward()
  Eigen::MatrixXf fuse_w;      // cb x views cb, column v cb + c: view v's bottleneck channel c
  std::vector<std::unique_ptr<PackedGemm>> fuse_gemm;  // one per view's block of fuse_w
  std::unique_ptr<PackedGemm> fused_taps_gemm;
  Norm fuse_norm;
  std::vector<Deconv> dec;
  std::vector<Norm> dec_norm;
  // The 3x3 output conv the same way as the transposed ones (tap products per input pixel,
  // then a gather): as an im2col GEMM its 3 output channels would leave most of the GEMM
  // kernel's rows idle. Rows (ky 3 + kx) 3 + c, zero-padded to two 16-row panels; a tap is
  // read as one 4-float packet (its 4th lane, the next tap's first value, is dropped).
  static constexpr Index kOutTapRows = 32;
  Conv out;
  Eigen::MatrixXf out_taps;  // kOutTapRows x base
  Index out_chunk_rows = 0;
  std::unique_ptr<PackedGemm> out_gemm;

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
    c.gemm = std::make_unique<PackedGemm>(c.w.data(), c.cout, c.cout, K, c.chunk_rows * c.out_size);
    c.w = Eigen::MatrixXf();  // the GEMM holds its own (packed) copy
    cat.emplace_back(Eigen::VectorXf::Zero(V * level_pixels(i) * cat_channels(i)));
    max_channels = std::max(max_channels, c.cout);
  }
  const Index pb = level_pixels(L - 1);
  for (int v = 0; v < V; ++v)
    fuse_gemm.push_back(
        std::make_unique<PackedGemm>(fuse_w.data() + Index(v) * cb * cb, cb, cb, cb, pb));
  fused.setZero(cb * pb);
  // A chunk of r input rows needs the row either side: a ring of r + 2 rows.
  auto ring_rows = [&](Index row_floats, Index rows) {
    return std::clamp<Index>(kChunkFloats / row_floats - 2, 1, rows);
  };
  for (int j = 0; j < L; ++j) {
    Deconv& d = dec[std::size_t(j)];
    d.in_size = level_size(L - 1 - j);
    d.depth = j == 0 ? cb : d.cin;
    const Index row_floats = Index(16) * d.cout * d.in_size;
    d.chunk_rows = ring_rows(row_floats, Index(V) * d.in_size);
    cols_floats = std::max(cols_floats, (d.chunk_rows + 2) * row_floats);
    d.gemm = std::make_unique<PackedGemm>(d.w.data(), Index(16) * d.cout, Index(16) * d.cout,
                                          d.depth, (d.chunk_rows + 2) * d.in_size);
    if (j > 0) d.w = Eigen::MatrixXf();  // as above; dec0's fused half is packed below
    max_channels = std::max(max_channels, d.cout);
  }
  fused_taps.setZero(Index(16) * dec[0].cout * pb);
  const Index m0 = Index(16) * dec[0].cout;
  fused_taps_gemm = std::make_unique<PackedGemm>(dec[0].w.data() + cb * m0, m0, m0, cb, pb);
  dec[0].w = Eigen::MatrixXf();
  top.setZero(Index(V) * s.size * s.size * s.base);
  out_taps.setZero(kOutTapRows, out.cin);
  for (int t = 0; t < 9; ++t)
    for (int c = 0; c < 3; ++c)
      out_taps.row(t * 3 + c) = out.w.row(c).segment(Index(t) * out.cin, out.cin);
  out.w = Eigen::MatrixXf();
  out_chunk_rows = ring_rows(kOutTapRows * s.size, Index(V) * s.size);
  cols_floats = std::max(cols_floats, (out_chunk_rows + 2) * kOutTapRows * s.size);
  out_gemm = std::make_unique<PackedGemm>(out_taps.data(), kOutTapRows, kOutTapRows, out.cin,
                                          (out_chunk_rows + 2) * s.size);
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
  const Index pix_floats = Index(16) * c;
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
      auto emit = [&](int ox, const float* const* t, int nt) {
        float* out = drow + Index(ox) * dst.stride;
        if (nt == 4)
          mvpcc_kernel_detail::sum_taps<4>(t, c, out, s.data(), q.data());
        else if (nt == 2)
          mvpcc_kernel_detail::sum_taps<2>(t, c, out, s.data(), q.data());
        else
          mvpcc_kernel_detail::sum_taps<1>(t, c, out, s.data(), q.data());
      };
      // Along x: column 2 n takes (kx 1, ix n) and (kx 3, ix n - 1), column 2 n + 1 takes
      // (kx 2, ix n) and (kx 0, ix n + 1); only the first and the last column lose one.
      for (int n = 0; n < W; ++n) {
        const float* t[4];
        int nt = 0;
        for (int a = 0; a < ny; ++a) {
          const float* r = rows[a] + n * pix_floats + ky[a] * 4 * c;
          t[nt++] = r + c;
          if (n > 0) t[nt++] = r - pix_floats + 3 * c;
        }
        emit(2 * n, t, nt);
        nt = 0;
        for (int a = 0; a < ny; ++a) {
          const float* r = rows[a] + n * pix_floats + ky[a] * 4 * c;
          t[nt++] = r + 2 * c;
          if (n + 1 < W) t[nt++] = r + pix_floats;
        }
        emit(2 * n + 1, t, nt);
      }
      sum.col(v).head(c) += s.cast<double>();
      sumsq.col(v).head(c) += q.cast<double>();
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
    for (Index i = p0, e = std::min(pixels, p0 + kPart); i < e; ++i)
      mvpcc_kernel_detail::add_moments(p + i * x.stride, c, s.data(), q.data());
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
  for (Index i = 0; i < pixels; ++i)
    mvpcc_kernel_detail::affine_act(p + i * x.stride, sc.data(), of.data(), slope, c);
}

// The output conv 3x3 pad 1 (tap products of `top` in a ring, summed per output pixel) and
// the sigmoid, into out in the I/O layout.
void MvpccKernel::Impl::output(const float* in, float* out_views) noexcept {
  const int S = spec.size;
  const Index rows = Index(spec.views) * S, pix_floats = kOutTapRows;
  TapRing ring{cols.data(), pix_floats, S, out_chunk_rows + 2, 0};
  const Eigen::Array4f bias(out.b[0], out.b[1], out.b[2], 0.0f);
  using Tap = Eigen::Map<const Eigen::Array4f>;
  for (Index g0 = 0; g0 < rows; g0 += out_chunk_rows) {
    const Index g1 = std::min(rows, g0 + out_chunk_rows);
    produce(&ring, std::min(rows, g1 + 1), *out_gemm, in, nullptr);
    for (Index g = g0; g < g1; ++g) {
      const Index v = g / S;
      const int oy = int(g % S);
      const float* rows3[3];
      int kys[3], ny = 0;
      for (int ky = 0; ky < 3; ++ky)
        if (oy + ky - 1 >= 0 && oy + ky - 1 < S) {
          kys[ny] = ky;
          rows3[ny++] = ring.row(v * S + oy + ky - 1);
        }
      float* o = out_views + g * S * 3;
      for (int ox = 0; ox < S; ++ox, o += 3) {
        Eigen::Array4f acc = bias;
        const int kx0 = ox == 0 ? 1 : 0, kx1 = ox == S - 1 ? 2 : 3;
        for (int a = 0; a < ny; ++a)
          for (int kx = kx0; kx < kx1; ++kx)
            acc += Tap(rows3[a] + Index(ox + kx - 1) * pix_floats + (kys[a] * 3 + kx) * 3);
        acc = acc.logistic();
        o[0] = acc[0];
        o[1] = acc[1];
        o[2] = acc[2];
      }
    }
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
      for (Index p = 0; p < V * pixels; ++p)
        mvpcc_kernel_detail::affine_act(dst.data + p * dst.stride, scale.data(), offset.data(),
                                        kLeakySlope, c.cout);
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
    deconv(d, cat[std::size_t(L - 1 - j)].data(), dst, j == 0 ? fused_taps.data() : nullptr);
    const Index pixels = Index(4) * d.in_size * d.in_size;
    for (int v = 0; v < V; ++v) normalise(dst, pixels, d.cout, v, dec_norm[std::size_t(j)], 0.0f);
  }
  output(top.data(), out_views);
}

MvpccKernel::MvpccKernel(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
MvpccKernel::~MvpccKernel() = default;

std::unique_ptr<MvpccKernel> MvpccKernel::load(const seg::WeightFile& f, std::string* error) {
  auto k = std::make_unique<Impl>();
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

std::size_t MvpccKernel::values_per_call() const noexcept {
  const MvpccSpec& s = impl_->spec;
  return std::size_t(s.views) * std::size_t(s.size) * std::size_t(s.size) * 3;
}

}  // namespace echosight::completion

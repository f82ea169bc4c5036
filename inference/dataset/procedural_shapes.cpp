#include "inference/dataset/procedural_shapes.h"

#include <algorithm>
#include <cmath>

#include "inference/dataset/mesh_builder.h"
#include "inference/seg_classes.h"

namespace echosight::seg {

namespace {
constexpr float kPiF = 3.14159265358979f;
auto lbl(SegClass c) { return static_cast<std::uint8_t>(c); }

}  // namespace

LabelledMesh random_airplane(DatasetRng& rng, float edge) {
  MeshBuilder b;
  const float L = rng.uniform(0.15f, 0.30f);
  const float r = L * rng.uniform(0.045f, 0.08f);
  b.add_spindle(L, r, rng.uniform(3.0f, 8.0f), edge, lbl(SegClass::kBody));

  // Wings.
  const float root = L * rng.uniform(0.14f, 0.26f);
  const float tip = root * rng.uniform(0.25f, 0.7f);
  const float span = L * rng.uniform(0.35f, 0.6f);
  const float sweep = span * rng.uniform(0.0f, 0.6f);
  const float dihedral = rng.uniform(-0.05f, 0.14f);
  const float wing_z = r * rng.uniform(-0.6f, 0.5f);
  const float wing_x = L * rng.uniform(-0.05f, 0.15f) + 0.5f * root;
  const float tr = rng.uniform(0.06f, 0.12f);
  for (float side : {1.0f, -1.0f})
    b.add_hexahedron(
        slab_corners(wing_x, side * 0.6f * r, wing_z, root, tip, span, sweep, dihedral, tr, side),
        edge, lbl(SegClass::kWing));

  // Tail: stabilisers and fin at the rear of the body.
  const float tail_root = L * rng.uniform(0.08f, 0.14f);
  const float tail_x = -0.5f * L + tail_root * rng.uniform(1.0f, 1.3f);
  const float stab_span = L * rng.uniform(0.1f, 0.2f);
  const float stab_z = rng.chance(0.2) ? r * rng.uniform(0.8f, 1.6f) : r * rng.uniform(-0.1f, 0.3f);
  for (float side : {1.0f, -1.0f})
    b.add_hexahedron(slab_corners(tail_x, side * 0.3f * r, stab_z, tail_root, tail_root * 0.5f,
                                  stab_span, stab_span * rng.uniform(0.1f, 0.6f), 0.0f, 0.1f, side),
                     edge, lbl(SegClass::kTail));
  const float fin_h = L * rng.uniform(0.1f, 0.2f);
  b.add_hexahedron(fin_corners(tail_x, 0.5f * r, tail_root * 1.1f, tail_root * 0.5f, fin_h,
                               fin_h * rng.uniform(0.3f, 1.0f), 0.012f * L),
                   edge, lbl(SegClass::kTail));

  // Engines: nacelles hung under the wings.
  const int per_side = rng.chance(0.3) ? 2 : 1;
  const float nac_len = L * rng.uniform(0.1f, 0.17f);
  const float nac_r = L * rng.uniform(0.022f, 0.04f);
  for (float side : {1.0f, -1.0f})
    for (int e = 0; e < per_side; ++e) {
      const float f = per_side == 1 ? rng.uniform(0.3f, 0.45f) : (e == 0 ? 0.3f : 0.6f);
      const float y = side * (0.6f * r + f * span);
      const float x = wing_x - f * sweep - 0.2f * root + 0.3f * nac_len;
      const float z = wing_z + f * span * std::tan(dihedral) - nac_r - 0.5f * tr * root;
      b.add_spindle(nac_len, nac_r, 6.0f, edge, lbl(SegClass::kEngine),
                    Eigen::Affine3f(Eigen::Translation3f(x, y, z)));
    }
  LabelledMesh m = b.take();
  rest_on_ground(m);
  return m;
}

LabelledMesh random_ship(DatasetRng& rng, float edge) {
  MeshBuilder b;
  const float L = rng.uniform(0.15f, 0.30f);
  const float W = 0.5f * L * rng.uniform(0.14f, 0.26f);  // half beam
  const float D = L * rng.uniform(0.04f, 0.09f);         // draught of the rounded bottom
  const float F = L * rng.uniform(0.03f, 0.07f);         // freeboard (vertical wall height)
  const float bow = rng.uniform(1.5f, 2.5f), stern = rng.uniform(4.0f, 10.0f);
  const auto half_width = [&](float s) {  // s in [-1, 1], bow at +1
    const float e = s > 0 ? bow : stern;
    return W * std::sqrt(std::max(0.0f, 1 - std::pow(std::fabs(s), e)));
  };
  const auto depth_at = [&](float s) { return D * (0.35f + 0.65f * half_width(s) / W); };
  const int nu = cells_for(L, edge);
  const int nv = cells_for(kPiF * W, edge);
  // Rounded bottom: theta from one side (pi) through the keel (3pi/2) to the other (2pi).
  b.add_patch(
      [&](float u, float v) {
        const float s = 2 * u - 1, th = kPiF * (1 + v);
        return Eigen::Vector3f(0.5f * L * s, half_width(s) * std::cos(th),
                               depth_at(s) * std::sin(th));
      },
      nu, nv, lbl(SegClass::kHull));
  for (float side : {1.0f, -1.0f})
    b.add_patch(
        [&](float u, float v) {
          const float s = 2 * u - 1;
          return Eigen::Vector3f(0.5f * L * s, side * half_width(s), v * F);
        },
        nu, cells_for(F, edge), lbl(SegClass::kHull));
  b.add_patch(
      [&](float u, float v) {
        const float s = 2 * u - 1;
        return Eigen::Vector3f(0.5f * L * s, (2 * v - 1) * half_width(s), F);
      },
      nu, cells_for(2 * W, edge), lbl(SegClass::kDeck));

  // Superstructure: bridge block, optional second cabin, funnel, mast.
  const float bx = L * rng.uniform(-0.25f, 0.15f);
  const float bl = L * rng.uniform(0.06f, 0.14f);
  const float bw = half_width(2 * bx / L) * rng.uniform(0.5f, 0.85f);
  const float bh = L * rng.uniform(0.04f, 0.1f);
  b.add_box({bx, 0, F + 0.5f * bh}, {bl, bw, 0.5f * bh}, edge, lbl(SegClass::kSuperstructure));
  if (rng.chance(0.5)) {
    const float cx = bx + (rng.chance(0.5) ? 1.0f : -1.0f) * (bl + L * rng.uniform(0.06f, 0.12f));
    const float cw = half_width(std::clamp(2 * cx / L, -0.95f, 0.95f)) * rng.uniform(0.4f, 0.7f);
    const float ch = bh * rng.uniform(0.4f, 0.7f);
    b.add_box({cx, 0, F + 0.5f * ch}, {L * rng.uniform(0.03f, 0.07f), cw, 0.5f * ch}, edge,
              lbl(SegClass::kSuperstructure));
  }
  if (rng.chance(0.6)) {  // funnel: vertical spindle behind the bridge
    const float fr = L * rng.uniform(0.015f, 0.03f), fh = L * rng.uniform(0.05f, 0.1f);
    const Eigen::Affine3f up = Eigen::Translation3f(bx - bl - fr, 0, F + bh) *
                               Eigen::AngleAxisf(-0.5f * kPiF, Eigen::Vector3f::UnitY());
    b.add_spindle(2 * fh, fr, 8.0f, edge, lbl(SegClass::kSuperstructure), up);
  }
  if (rng.chance(0.5)) {  // mast on the bridge roof
    const float mh = L * rng.uniform(0.05f, 0.12f);
    b.add_box({bx, 0, F + bh + 0.5f * mh}, {0.004f, 0.004f, 0.5f * mh}, edge,
              lbl(SegClass::kSuperstructure));
  }
  LabelledMesh m = b.take();
  rest_on_ground(m);
  return m;
}

}  // namespace echosight::seg

#include "inference/dataset/ship_layouts.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "inference/dataset/mesh_builder.h"
#include "inference/dataset/named_mix.h"
#include "inference/dataset/procedural_shapes.h"
#include "inference/seg_classes.h"

namespace echosight::seg {

namespace {
// Names of their own: a unity build puts this file beside the other generators.
auto ship_part(SegClass c) { return static_cast<std::uint8_t>(c); }

template <class T>
T pick_kind(DatasetRng& rng, const std::vector<T>& from) {
  return from[static_cast<std::size_t>(rng.integer(0, static_cast<int>(from.size()) - 1))];
}

// The hull's proportions, drawn per form (fractions of the length L).
struct HullShape {
  float L = 0, W = 0, D = 0, F = 0;  // length, half beam, depth below the sheer, freeboard
  float bow = 2, stern = 6;          // plan-form exponents: larger is blunter
  float half_width(float s) const {  // s in [-1, 1], bow at +1
    const float e = s > 0 ? bow : stern;
    return W * std::sqrt(std::max(0.0f, 1 - std::pow(std::fabs(s), e)));
  }
  float depth_at(float s) const { return D * (0.35f + 0.65f * half_width(s) / W); }
};

HullShape draw_hull(DatasetRng& rng, HullForm form) {
  HullShape h;
  h.L = rng.uniform(0.15f, 0.30f);
  const float L = h.L;
  switch (form) {
    case HullForm::kMerchant:
      h.W = 0.5f * L * rng.uniform(0.14f, 0.22f);
      h.D = L * rng.uniform(0.05f, 0.09f);
      h.F = L * rng.uniform(0.03f, 0.06f);
      h.bow = rng.uniform(1.5f, 2.5f);
      h.stern = rng.uniform(4.0f, 10.0f);
      break;
    case HullForm::kVHull:
      h.W = 0.5f * L * rng.uniform(0.22f, 0.32f);
      h.D = L * rng.uniform(0.05f, 0.08f);
      h.F = L * rng.uniform(0.04f, 0.07f);
      h.bow = rng.uniform(1.1f, 1.5f);     // a fine entry
      h.stern = rng.uniform(6.0f, 12.0f);  // a square transom
      break;
    case HullForm::kBarge:
      h.W = 0.5f * L * rng.uniform(0.25f, 0.40f);
      h.D = L * rng.uniform(0.03f, 0.05f);
      h.F = L * rng.uniform(0.04f, 0.07f);
      h.bow = rng.uniform(6.0f, 10.0f);  // boxy at both ends
      h.stern = rng.uniform(6.0f, 10.0f);
      break;
    case HullForm::kSailing:
      h.W = 0.5f * L * rng.uniform(0.10f, 0.16f);
      h.D = L * rng.uniform(0.03f, 0.05f);
      h.F = L * rng.uniform(0.02f, 0.04f);
      h.bow = rng.uniform(1.3f, 2.0f);
      h.stern = rng.uniform(2.5f, 4.0f);
      break;
  }
  return h;
}

// The hull below the sheer line (z = F) and the deck on it.
void add_hull_and_deck(MeshBuilder& b, const HullShape& h, HullForm form, float edge) {
  const float L = h.L;
  const int nu = cells_for(L, edge);
  const int nv = cells_for(std::numbers::pi_v<float> * h.W, edge);
  const auto hull = ship_part(SegClass::kHull);
  float flare = 1.0f;  // deck half width over the wall's foot
  switch (form) {
    case HullForm::kMerchant:
    case HullForm::kSailing:
      // Round bilge: from one side (pi) through the keel (3 pi / 2) to the other (2 pi).
      b.add_patch(
          [&](float u, float v) {
            const float s = 2 * u - 1, th = std::numbers::pi_v<float> * (1 + v);
            return Eigen::Vector3f(0.5f * L * s, h.half_width(s) * std::cos(th),
                                   h.depth_at(s) * std::sin(th));
          },
          nu, nv, hull);
      for (float side : {1.0f, -1.0f})
        b.add_patch(
            [&](float u, float v) {
              const float s = 2 * u - 1;
              return Eigen::Vector3f(0.5f * L * s, side * h.half_width(s), v * h.F);
            },
            nu, cells_for(h.F, edge), hull);
      break;
    case HullForm::kVHull:
      // A V bottom from chine to keel to chine, then sides that flare out to the sheer.
      flare = 1.2f;
      b.add_patch(
          [&](float u, float v) {
            const float s = 2 * u - 1, c = 2 * v - 1;
            return Eigen::Vector3f(0.5f * L * s, c * h.half_width(s),
                                   -h.depth_at(s) * (1 - std::fabs(c)));
          },
          nu, nv, hull);
      for (float side : {1.0f, -1.0f})
        b.add_patch(
            [&](float u, float v) {
              const float s = 2 * u - 1;
              return Eigen::Vector3f(0.5f * L * s, side * h.half_width(s) * (1 + 0.2f * v),
                                     v * h.F);
            },
            nu, cells_for(h.F, edge), hull);
      break;
    case HullForm::kBarge:
      // Flat bottom, vertical sides from the bottom to the sheer.
      b.add_patch(
          [&](float u, float v) {
            const float s = 2 * u - 1;
            return Eigen::Vector3f(0.5f * L * s, (2 * v - 1) * h.half_width(s), -h.D);
          },
          nu, cells_for(2 * h.W, edge), hull);
      for (float side : {1.0f, -1.0f})
        b.add_patch(
            [&](float u, float v) {
              const float s = 2 * u - 1;
              return Eigen::Vector3f(0.5f * L * s, side * h.half_width(s), -h.D + v * (h.F + h.D));
            },
            nu, cells_for(h.F + h.D, edge), hull);
      break;
  }
  b.add_patch(
      [&](float u, float v) {
        const float s = 2 * u - 1;
        return Eigen::Vector3f(0.5f * L * s, (2 * v - 1) * flare * h.half_width(s), h.F);
      },
      nu, cells_for(2 * flare * h.W, edge), ship_part(SegClass::kDeck));
}

// Removes the faces for which `drop` holds of any corner; vertices stay (unreferenced ones are
// harmless: clouds are sampled from faces).
template <class Pred>
void drop_faces(LabelledMesh& m, Pred drop) {
  std::size_t kept = 0;
  for (std::size_t i = 0; i < m.faces.size(); ++i) {
    const auto& f = m.faces[i];
    if (drop(m.vertices[f[0]]) || drop(m.vertices[f[1]]) || drop(m.vertices[f[2]])) continue;
    m.faces[kept] = f;
    m.face_labels[kept] = m.face_labels[i];
    ++kept;
  }
  m.faces.resize(kept);
  m.face_labels.resize(kept);
}

}  // namespace

const char* hull_form_name(HullForm h) {
  switch (h) {
    case HullForm::kMerchant:
      return "merchant";
    case HullForm::kVHull:
      return "v_hull";
    case HullForm::kBarge:
      return "barge";
    case HullForm::kSailing:
      return "sailing";
  }
  return "?";
}
const char* bridge_place_name(BridgePlace b) {
  switch (b) {
    case BridgePlace::kAft:
      return "aft";
    case BridgePlace::kMidship:
      return "midship";
    case BridgePlace::kForward:
      return "forward";
  }
  return "?";
}
const char* topside_name(Topside t) {
  switch (t) {
    case Topside::kPlain:
      return "plain";
    case Topside::kCranes:
      return "cranes";
    case Topside::kFunnels:
      return "funnels";
    case Topside::kMasts:
      return "masts";
  }
  return "?";
}
const char* ship_damage_name(ShipDamage d) {
  switch (d) {
    case ShipDamage::kNone:
      return "none";
    case ShipDamage::kBrokenInTwo:
      return "broken_in_two";
    case ShipDamage::kBowGone:
      return "bow_gone";
    case ShipDamage::kBridgeGone:
      return "bridge_gone";
  }
  return "?";
}

bool held_out_ship_family(HullForm h, BridgePlace b, Topside t) {
  return static_cast<int>(t) == (static_cast<int>(h) + static_cast<int>(b)) % 4;
}

namespace {
const std::vector<ShipMix>& named_ship_mixes() {
  using H = HullForm;
  using B = BridgePlace;
  using T = Topside;
  using F = ShipMix::Families;
  const std::vector<H> every_hull = {H::kMerchant, H::kVHull, H::kBarge, H::kSailing};
  const std::vector<B> every_bridge = {B::kAft, B::kMidship, B::kForward};
  const std::vector<T> every_topside = {T::kPlain, T::kCranes, T::kFunnels, T::kMasts};
  static const std::vector<ShipMix> mixes = {
      {"seen", {H::kMerchant, H::kVHull}, {B::kAft, B::kMidship}, {T::kPlain, T::kFunnels}},
      {"unseen", {H::kBarge, H::kSailing}, {B::kForward}, {T::kCranes, T::kMasts}},
      {"all", every_hull, every_bridge, every_topside},
      {"train_families", every_hull, every_bridge, every_topside, F::kTrain},
      {"held_out_families", every_hull, every_bridge, every_topside, F::kHeldOut},
  };
  return mixes;
}
}  // namespace

std::vector<std::string> ship_mix_names() { return classic_and_mix_names(named_ship_mixes()); }

const ShipMix* find_ship_mix(const std::string& name, std::string* error) {
  return find_named_mix(named_ship_mixes(), name, "ship mix", error);
}

const ShipMix* ship_mix_option(const std::string& name, std::string* error) {
  return name == "classic" ? nullptr : find_ship_mix(name, error);
}

LabelledMesh procedural_ship(DatasetRng& rng, float edge, const ShipMix* mix) {
  return mix ? layout_ship(rng, edge, random_ship_layout(rng, *mix)) : random_ship(rng, edge);
}

ShipLayout random_ship_layout(DatasetRng& rng, const ShipMix& mix) {
  ShipLayout l;
  l.hull = pick_kind(rng, mix.hulls);
  l.bridge = pick_kind(rng, mix.bridges);
  if (mix.families == ShipMix::Families::kAll) {
    l.topside = pick_kind(rng, mix.topsides);
  } else {
    // Every kept family equally often: each (hull, bridge) pair keeps 1 topside, or 3.
    std::vector<Topside> kept;
    for (Topside t : mix.topsides)
      if (held_out_ship_family(l.hull, l.bridge, t) ==
          (mix.families == ShipMix::Families::kHeldOut))
        kept.push_back(t);
    l.topside = pick_kind(rng, kept);
  }
  if (rng.chance(mix.damaged)) l.damage = static_cast<ShipDamage>(rng.integer(1, 3));
  if (rng.chance(mix.heeled))
    l.heel_rad = (rng.chance(0.5) ? 1.0f : -1.0f) * rng.uniform(20.0f, 70.0f) *
                 std::numbers::pi_v<float> / 180.0f;
  if (rng.chance(mix.fouled)) l.fouling_lumps = rng.integer(10, 40);
  return l;
}

LabelledMesh layout_ship(DatasetRng& rng, float edge, const ShipLayout& lay) {
  MeshBuilder b;
  const HullShape h = draw_hull(rng, lay.hull);
  const float L = h.L, F = h.F;
  add_hull_and_deck(b, h, lay.hull, edge);
  const auto hull = ship_part(SegClass::kHull);
  const auto sup = ship_part(SegClass::kSuperstructure);
  if (lay.hull == HullForm::kSailing) {
    // A fin keel under the middle and a spade rudder aft, both hull.
    const float keel_root = L * rng.uniform(0.12f, 0.2f), keel_h = L * rng.uniform(0.1f, 0.18f);
    const float keel_x = L * rng.uniform(0.0f, 0.1f) + 0.5f * keel_root;
    b.add_hexahedron(fin_corners(keel_x, -0.8f * h.D, keel_root, 0.6f * keel_root, -keel_h,
                                 0.3f * keel_h, 0.012f * L),
                     edge, hull);
    const float rud = L * rng.uniform(0.05f, 0.08f);
    b.add_hexahedron(fin_corners(-0.38f * L + rud, -0.5f * h.D, rud, 0.8f * rud, -0.6f * keel_h,
                                 0.1f * rud, 0.008f * L),
                     edge, hull);
  }

  // The bridge (a cabin trunk on a yacht): its station from the layout.
  float bx = 0;
  switch (lay.bridge) {
    case BridgePlace::kAft:
      bx = L * rng.uniform(-0.38f, -0.26f);
      break;
    case BridgePlace::kMidship:
      bx = L * rng.uniform(-0.1f, 0.1f);
      break;
    case BridgePlace::kForward:
      bx = L * rng.uniform(0.14f, 0.26f);
      break;
  }
  const bool yacht = lay.hull == HullForm::kSailing;
  const float bl = L * (yacht ? rng.uniform(0.12f, 0.22f) : rng.uniform(0.06f, 0.14f));
  const float bw = h.half_width(2 * bx / L) * rng.uniform(0.5f, 0.85f);
  const float tiers_h = L * (yacht ? rng.uniform(0.015f, 0.03f) : rng.uniform(0.04f, 0.1f));
  // A collapsed bridge leaves a stump a fifth of its height.
  const float bh = lay.damage == ShipDamage::kBridgeGone ? 0.2f * tiers_h : tiers_h;
  b.add_box({bx, 0, F + 0.5f * bh}, {0.5f * bl, bw, 0.5f * bh}, edge, sup);
  const int upper_tiers = yacht || lay.damage == ShipDamage::kBridgeGone ? 0 : rng.integer(0, 2);
  for (int k = 1; k <= upper_tiers; ++k) {  // a wheelhouse on top, narrower each tier
    const float th = tiers_h * rng.uniform(0.4f, 0.6f);
    b.add_box({bx, 0, F + tiers_h + (k - 0.5f) * th},
              {0.5f * bl * (1 - 0.2f * k), bw * (1 - 0.15f * k), 0.5f * th}, edge, sup);
  }

  // What the deck carries, kept clear of the bridge.
  const auto deck_station = [&](float lo, float hi) {
    for (int attempt = 0; attempt < 8; ++attempt) {
      const float x = L * rng.uniform(lo, hi);
      if (std::fabs(x - bx) > 0.5f * bl + 0.04f * L) return x;
    }
    return bx + (bx > 0 ? -1.0f : 1.0f) * (0.5f * bl + 0.08f * L);
  };
  switch (lay.topside) {
    case Topside::kPlain:
      break;
    case Topside::kCranes: {
      // Deck cranes: a post and a jib raised 30-60 degrees, slewed at random.
      const int n = rng.integer(2, 4);
      for (int k = 0; k < n; ++k) {
        const float x = deck_station(-0.35f, 0.35f);
        const float post_h = L * rng.uniform(0.05f, 0.1f), post_r = 0.006f * L;
        b.add_box({x, 0, F + 0.5f * post_h}, {post_r, post_r, 0.5f * post_h}, edge, sup);
        const float jib = L * rng.uniform(0.1f, 0.2f);
        const float raise = rng.uniform(0.52f, 1.05f),
                    slew = rng.uniform(0.0f, 2 * std::numbers::pi_v<float>);
        const Eigen::Affine3f at = Eigen::Translation3f(x, 0, F + 0.8f * post_h) *
                                   Eigen::AngleAxisf(slew, Eigen::Vector3f::UnitZ()) *
                                   Eigen::AngleAxisf(-raise, Eigen::Vector3f::UnitY());
        b.add_box({0.5f * jib, 0, 0}, {0.5f * jib, 0.6f * post_r, 0.6f * post_r}, edge, sup, at);
      }
      break;
    }
    case Topside::kFunnels: {
      const int n = rng.integer(1, 2);
      const float fr = L * rng.uniform(0.015f, 0.03f), fh = L * rng.uniform(0.06f, 0.12f);
      for (int k = 0; k < n; ++k) {
        const float x = bx - 0.5f * bl - fr - static_cast<float>(k) * 3.0f * fr;
        const Eigen::Affine3f up =
            Eigen::Translation3f(x, 0, F + bh) *
            Eigen::AngleAxisf(-0.5f * std::numbers::pi_v<float>, Eigen::Vector3f::UnitY());
        b.add_spindle(2 * fh, fr, 8.0f, edge, sup, up);
      }
      break;
    }
    case Topside::kMasts: {
      // One or two tall masts (a yacht's carries a boom), each with a cross tree.
      const int n = yacht ? 1 : rng.integer(1, 2);
      for (int k = 0; k < n; ++k) {
        const float x = yacht ? bx + 0.5f * bl + 0.02f * L : deck_station(-0.3f, 0.35f);
        const float mh = L * (yacht ? rng.uniform(0.5f, 0.8f) : rng.uniform(0.15f, 0.3f));
        const float mr = 0.005f * L;
        b.add_box({x, 0, F + 0.5f * mh}, {mr, mr, 0.5f * mh}, edge, sup);
        b.add_box({x, 0, F + 0.75f * mh}, {mr, 0.15f * mh, mr}, edge, sup);
        if (yacht) {
          const float boom = L * rng.uniform(0.25f, 0.4f);
          b.add_box({x - 0.5f * boom, 0, F + 0.12f * mh}, {0.5f * boom, mr, mr}, edge, sup);
        }
      }
      break;
    }
  }

  // Damage, drawn after the geometry (the same seed gives the same ship, whole or not).
  const float cut = L * rng.uniform(-0.2f, 0.2f);
  const float bow_cut = L * rng.uniform(0.18f, 0.32f);
  const float turn = (rng.chance(0.5) ? 1.0f : -1.0f) * rng.uniform(0.17f, 0.6f);
  const float gap = L * rng.uniform(0.02f, 0.06f);
  LabelledMesh& m = b.mesh();
  if (lay.damage == ShipDamage::kBowGone) {
    drop_faces(m, [&](const Eigen::Vector3f& v) { return v.x() > bow_cut; });
  } else if (lay.damage == ShipDamage::kBrokenInTwo) {
    // The hull torn at `cut`: faces across the tear go, and the fore part lies turned off the
    // aft part's line, `gap` away.
    drop_faces(m, [&](const Eigen::Vector3f& v) { return std::fabs(v.x() - cut) < 0.5f * gap; });
    const Eigen::Affine3f fore = Eigen::Translation3f(cut + gap, 0, 0) *
                                 Eigen::AngleAxisf(turn, Eigen::Vector3f::UnitZ()) *
                                 Eigen::Translation3f(-cut - gap, 0, 0);
    for (Eigen::Vector3f& v : m.vertices)
      if (v.x() > cut) v = fore * v;
  }
  if (lay.heel_rad != 0) {
    const Eigen::AngleAxisf roll(lay.heel_rad, Eigen::Vector3f::UnitX());
    for (Eigen::Vector3f& v : m.vertices) v = roll * v;
  }
  if (lay.fouling_lumps > 0) add_fouling_lumps(b, rng, lay.fouling_lumps, L, edge);
  LabelledMesh out = b.take();
  rest_on_ground(out);
  return out;
}

}  // namespace echosight::seg

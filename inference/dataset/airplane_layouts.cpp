#include "inference/dataset/airplane_layouts.h"

#include <algorithm>
#include <cmath>

#include "inference/dataset/mesh_builder.h"
#include "inference/dataset/named_mix.h"
#include "inference/dataset/procedural_shapes.h"
#include "inference/seg_classes.h"

namespace echosight::seg {

namespace {
// Names of their own: a unity build puts this file beside procedural_shapes.cpp.
constexpr float kLayoutPi = 3.14159265358979f;
auto part(SegClass c) { return static_cast<std::uint8_t>(c); }

template <class T>
T pick(DatasetRng& rng, const std::vector<T>& from) {
  return from[static_cast<std::size_t>(rng.integer(0, static_cast<int>(from.size()) - 1))];
}

// The wing of one side, for placing what hangs on it: position of its leading edge, chord and
// lower surface at a fraction f of its span.
struct Wing {
  float x_le, z, root, tip, span, sweep, dihedral, thickness;
  float y0;  // root, from the centre line
  float x_at(float f) const { return x_le - f * sweep; }
  float chord_at(float f) const { return root + (tip - root) * f; }
  float z_at(float f) const { return z + f * span * std::tan(dihedral); }
  float bottom_at(float f) const { return z_at(f) - 0.5f * thickness * chord_at(f); }
};

void add_wing(MeshBuilder& b, const Wing& w, float side, float span, float edge) {
  const float f = span / w.span;  // a wing broken off at f of its span ends there
  b.add_hexahedron(slab_corners(w.x_le, side * w.y0, w.z, w.root, w.chord_at(f), span, f * w.sweep,
                                w.dihedral, w.thickness, side),
                   edge, part(SegClass::kWing));
}

void add_propeller(MeshBuilder& b, const Eigen::Vector3f& hub, float blade, float width,
                   float phase, float edge) {
  for (int k = 0; k < 3; ++k) {
    const Eigen::Affine3f at =
        Eigen::Translation3f(hub) *
        Eigen::AngleAxisf(phase + static_cast<float>(k) * 2.0f * kLayoutPi / 3.0f,
                          Eigen::Vector3f::UnitX());
    b.add_box({0, 0, 0.5f * blade}, {0.15f * width, 0.5f * width, 0.5f * blade}, edge,
              part(SegClass::kEngine), at);
  }
}

}  // namespace

const char* engine_mount_name(EngineMount m) {
  switch (m) {
    case EngineMount::kUnderWing:
      return "under_wing";
    case EngineMount::kPylon:
      return "pylon";
    case EngineMount::kRearFuselage:
      return "rear_fuselage";
    case EngineMount::kPropeller:
      return "propeller";
  }
  return "?";
}
const char* tail_kind_name(TailKind t) {
  switch (t) {
    case TailKind::kConventional:
      return "conventional";
    case TailKind::kT:
      return "t";
    case TailKind::kV:
      return "v";
    case TailKind::kTwin:
      return "twin";
  }
  return "?";
}
const char* wing_height_name(WingHeight w) {
  switch (w) {
    case WingHeight::kLow:
      return "low";
    case WingHeight::kMid:
      return "mid";
    case WingHeight::kHigh:
      return "high";
  }
  return "?";
}
const char* damage_name(Damage d) {
  switch (d) {
    case Damage::kNone:
      return "none";
    case Damage::kWingTip:
      return "wing_tip";
    case Damage::kFin:
      return "fin";
    case Damage::kEngine:
      return "engine";
  }
  return "?";
}

bool held_out_family(EngineMount e, WingHeight w, TailKind t) {
  // A Latin-square pick: the tail index is the sum of the other two, modulo the 4 tails.
  return static_cast<int>(t) == (static_cast<int>(e) + static_cast<int>(w)) % 4;
}

namespace {
const std::vector<AirplaneMix>& named_mixes() {
  using E = EngineMount;
  using T = TailKind;
  using W = WingHeight;
  using F = AirplaneMix::Families;
  const std::vector<E> every_engine = {E::kUnderWing, E::kPylon, E::kRearFuselage, E::kPropeller};
  const std::vector<T> every_tail = {T::kConventional, T::kT, T::kV, T::kTwin};
  const std::vector<W> every_wing = {W::kLow, W::kMid, W::kHigh};
  static const std::vector<AirplaneMix> mixes = {
      {"seen", {E::kUnderWing, E::kPylon}, {T::kConventional, T::kT}, {W::kLow, W::kMid}},
      {"unseen", {E::kRearFuselage, E::kPropeller}, {T::kV, T::kTwin}, {W::kHigh}},
      {"all", every_engine, every_tail, every_wing},
      {"train_families", every_engine, every_tail, every_wing, F::kTrain},
      {"held_out_families", every_engine, every_tail, every_wing, F::kHeldOut},
  };
  return mixes;
}
}  // namespace

std::vector<std::string> airplane_mix_names() { return classic_and_mix_names(named_mixes()); }

const AirplaneMix* find_airplane_mix(const std::string& name, std::string* error) {
  return find_named_mix(named_mixes(), name, "airplane mix", error);
}

LabelledMesh procedural_airplane(DatasetRng& rng, float edge, const AirplaneMix* mix) {
  return mix ? layout_airplane(rng, edge, random_layout(rng, *mix)) : random_airplane(rng, edge);
}

const AirplaneMix* airplane_mix_option(const std::string& name, std::string* error) {
  return name == "classic" ? nullptr : find_airplane_mix(name, error);
}

AirplaneLayout random_layout(DatasetRng& rng, const AirplaneMix& mix) {
  AirplaneLayout l;
  l.engines = pick(rng, mix.engines);
  if (mix.families == AirplaneMix::Families::kAll) {
    l.tail = pick(rng, mix.tails);
    l.wing = pick(rng, mix.wings);
  } else {
    // Engines and wing first, then a tail the families allow with them: every kept family is
    // drawn equally often (each (engines, wing) pair keeps 1 tail, or 3).
    l.wing = pick(rng, mix.wings);
    std::vector<TailKind> tails;
    for (TailKind t : mix.tails)
      if (held_out_family(l.engines, l.wing, t) ==
          (mix.families == AirplaneMix::Families::kHeldOut))
        tails.push_back(t);
    l.tail = pick(rng, tails);
  }
  const bool four = rng.chance(mix.four_engines);
  l.engines_per_side = four && l.engines != EngineMount::kRearFuselage ? 2 : 1;
  if (rng.chance(mix.damaged)) l.damage = static_cast<Damage>(rng.integer(1, 3));
  if (rng.chance(mix.fouled)) l.fouling_lumps = rng.integer(10, 40);
  return l;
}

LabelledMesh layout_airplane(DatasetRng& rng, float edge, const AirplaneLayout& lay) {
  MeshBuilder b;
  const float L = rng.uniform(0.15f, 0.30f);
  const float r = L * rng.uniform(0.045f, 0.08f);
  b.add_spindle(L, r, rng.uniform(3.0f, 8.0f), edge, part(SegClass::kBody));

  // Wings: the classic generator's ranges; the height (and the dihedral that goes with it: high
  // wings droop, low wings rise) from the layout.
  Wing w{};
  w.root = L * rng.uniform(0.14f, 0.26f);
  w.tip = w.root * rng.uniform(0.25f, 0.7f);
  w.span = L * rng.uniform(0.35f, 0.6f);
  w.sweep = w.span * rng.uniform(0.0f, 0.6f);
  switch (lay.wing) {
    case WingHeight::kLow:
      w.z = r * rng.uniform(-0.75f, -0.45f);
      w.dihedral = rng.uniform(0.02f, 0.14f);
      break;
    case WingHeight::kMid:
      w.z = r * rng.uniform(-0.2f, 0.2f);
      w.dihedral = rng.uniform(-0.05f, 0.1f);
      break;
    case WingHeight::kHigh:
      w.z = r * rng.uniform(0.55f, 0.8f);
      w.dihedral = rng.uniform(-0.08f, 0.04f);
      break;
  }
  w.x_le = L * rng.uniform(-0.05f, 0.15f) + 0.5f * w.root;
  w.thickness = rng.uniform(0.06f, 0.12f);
  w.y0 = 0.6f * r;
  float span_of[2] = {w.span, w.span};  // side +1, side -1
  const int broken_side = rng.integer(0, 1);
  if (lay.damage == Damage::kWingTip) span_of[broken_side] *= rng.uniform(0.35f, 0.7f);
  add_wing(b, w, 1.0f, span_of[0], edge);
  add_wing(b, w, -1.0f, span_of[1], edge);

  // Tail.
  const float tail_root = L * rng.uniform(0.08f, 0.14f);
  const float tail_x = -0.5f * L + tail_root * rng.uniform(1.0f, 1.3f);
  const float stab_span = L * rng.uniform(0.1f, 0.2f);
  const float stab_sweep = stab_span * rng.uniform(0.1f, 0.6f);
  const float fin_h = L * rng.uniform(0.1f, 0.2f);
  const float fin_sweep = fin_h * rng.uniform(0.3f, 1.0f);
  const float fin_t = 0.012f * L;
  const bool fin_gone = lay.damage == Damage::kFin;
  const auto stabilisers = [&](float x_le, float z, float root_chord) {
    for (float side : {1.0f, -1.0f})
      b.add_hexahedron(slab_corners(x_le, side * 0.3f * r, z, root_chord, root_chord * 0.5f,
                                    stab_span, stab_sweep, 0.0f, 0.1f, side),
                       edge, part(SegClass::kTail));
  };
  switch (lay.tail) {
    case TailKind::kConventional:
      stabilisers(tail_x, r * rng.uniform(-0.1f, 0.3f), tail_root);
      if (!fin_gone)
        b.add_hexahedron(fin_corners(tail_x, 0.5f * r, tail_root * 1.1f, tail_root * 0.5f, fin_h,
                                     fin_sweep, fin_t),
                         edge, part(SegClass::kTail));
      break;
    case TailKind::kT:
      // The stabiliser on the fin's tip (its root chord there), so a broken fin takes it along.
      if (!fin_gone) {
        b.add_hexahedron(fin_corners(tail_x, 0.5f * r, tail_root * 1.1f, tail_root * 0.7f, fin_h,
                                     fin_sweep, fin_t),
                         edge, part(SegClass::kTail));
        stabilisers(tail_x - fin_sweep, 0.5f * r + fin_h, tail_root * 0.7f);
      }
      break;
    case TailKind::kV: {
      // Two fins in a V, 30-50 degrees from the horizontal, no separate stabiliser.
      const float v = rng.uniform(0.52f, 0.87f);
      const int gone = fin_gone ? rng.integer(0, 1) : -1;
      for (int k = 0; k < 2; ++k) {
        if (k == gone) continue;
        const float side = k == 0 ? 1.0f : -1.0f;
        b.add_hexahedron(
            slab_corners(tail_x, side * 0.2f * r, 0.4f * r, tail_root, tail_root * 0.5f,
                         1.2f * stab_span, stab_sweep, v, 0.1f, side),
            edge, part(SegClass::kTail));
      }
      break;
    }
    case TailKind::kTwin: {
      // A stabiliser with a fin at each tip.
      const float z = r * rng.uniform(0.0f, 0.3f);
      stabilisers(tail_x, z, tail_root);
      const int gone = fin_gone ? rng.integer(0, 1) : -1;
      for (int k = 0; k < 2; ++k) {
        if (k == gone) continue;
        const float y = (k == 0 ? 1.0f : -1.0f) * (0.3f * r + stab_span);
        b.add_hexahedron(fin_corners(tail_x - stab_sweep, z - 0.3f * fin_h, tail_root * 0.6f,
                                     tail_root * 0.4f, 0.8f * fin_h, 0.3f * fin_sweep, fin_t),
                         edge, part(SegClass::kTail),
                         Eigen::Affine3f(Eigen::Translation3f(0, y, 0)));
      }
      break;
    }
  }

  // Engines.
  const int per_side = lay.engines == EngineMount::kRearFuselage ? 1 : lay.engines_per_side;
  const float nac_len = L * rng.uniform(0.1f, 0.17f);
  const float nac_r = L * rng.uniform(0.022f, 0.04f);
  const int gone_side = rng.integer(0, 1), gone_index = rng.integer(0, per_side - 1);
  const float f_single = rng.uniform(0.3f, 0.45f);
  const float pylon_h = nac_r * rng.uniform(0.6f, 1.2f);
  const float rear_z = r * rng.uniform(0.2f, 0.5f);
  const float blade = nac_r * rng.uniform(2.0f, 3.0f);
  const float phase = rng.uniform(0.0f, 2.0f * kLayoutPi);
  const auto engine = part(SegClass::kEngine);
  for (int s = 0; s < 2; ++s) {
    const float side = s == 0 ? 1.0f : -1.0f;
    for (int e = 0; e < per_side; ++e) {
      if (lay.damage == Damage::kEngine && s == gone_side && e == gone_index) continue;
      const float f = per_side == 1 ? f_single : (e == 0 ? 0.3f : 0.6f);
      const float y = side * (w.y0 + f * w.span);
      // On a wing broken off inboard of it, the engine went with the wing.
      const bool on_wing = lay.engines != EngineMount::kRearFuselage;
      if (on_wing && f * w.span > 0.9f * span_of[s]) continue;
      switch (lay.engines) {
        case EngineMount::kUnderWing: {
          const float x = w.x_at(f) - 0.2f * w.root + 0.3f * nac_len;
          b.add_spindle(nac_len, nac_r, 6.0f, edge, engine,
                        Eigen::Affine3f(Eigen::Translation3f(x, y, w.bottom_at(f) - nac_r)));
          break;
        }
        case EngineMount::kPylon: {
          // Forward of the leading edge and below the wing, on a thin pylon.
          const float x = w.x_at(f) + 0.15f * nac_len;
          const float z = w.bottom_at(f) - pylon_h - nac_r;
          b.add_spindle(nac_len, nac_r, 6.0f, edge, engine,
                        Eigen::Affine3f(Eigen::Translation3f(x, y, z)));
          const float top = w.bottom_at(f) + 0.25f * w.thickness * w.chord_at(f);
          const float bottom = z + 0.5f * nac_r;
          b.add_box({x - 0.1f * nac_len, y, 0.5f * (top + bottom)},
                    {0.3f * nac_len, 0.12f * nac_r, 0.5f * (top - bottom)}, edge, engine);
          break;
        }
        case EngineMount::kRearFuselage: {
          // Beside the rear fuselage, ahead of the tail, on a stub pylon.
          const float x = tail_x + 0.55f * nac_len;
          const float ye = side * (0.9f * r + 1.2f * nac_r);
          b.add_spindle(nac_len, nac_r, 6.0f, edge, engine,
                        Eigen::Affine3f(Eigen::Translation3f(x, ye, rear_z)));
          const float inner = 0.3f * r, outer = std::fabs(ye) - 0.5f * nac_r;
          b.add_box({x, side * 0.5f * (inner + outer), rear_z},
                    {0.3f * nac_len, 0.5f * (outer - inner), 0.12f * nac_r}, edge, engine);
          break;
        }
        case EngineMount::kPropeller: {
          // A nacelle through the wing, sticking out ahead of it, with a three-blade propeller.
          const float len = 0.8f * nac_len;
          const float x = w.x_at(f) + 0.1f * len;
          const float z = w.z_at(f);
          b.add_spindle(len, nac_r, 4.0f, edge, engine,
                        Eigen::Affine3f(Eigen::Translation3f(x, y, z)));
          add_propeller(b, {x + 0.5f * len, y, z}, blade, nac_r, phase, edge);
          break;
        }
      }
    }
  }
  if (lay.fouling_lumps > 0) add_fouling_lumps(b, rng, lay.fouling_lumps, L, edge);
  LabelledMesh m = b.take();
  rest_on_ground(m);
  return m;
}

}  // namespace echosight::seg

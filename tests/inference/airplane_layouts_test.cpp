// Issue #26 item 1: airplane layouts beyond the classic generator, and the classic generator
// left drawing what it drew (the shipped weights' datasets are remade by their commands).
#include "inference/dataset/airplane_layouts.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <set>
#include <tuple>

#include "inference/dataset/dataset_generator.h"
#include "inference/dataset/procedural_shapes.h"
#include "inference/seg_classes.h"
#include "tests/inference/family_mix_checks.h"
#include "tests/inference/labelled_mesh_checks.h"

using namespace echosight::seg;

// Helper names of their own: a unity build joins this file with dataset_test.cpp.
namespace {

using echosight::seg::layout_checks::Extent;
using echosight::seg::layout_checks::mesh_fingerprint;
using echosight::seg::layout_checks::part_extent;
using echosight::seg::layout_checks::part_labels;

AirplaneLayout make_layout(EngineMount e, TailKind t, WingHeight w) {
  AirplaneLayout l;
  l.engines = e;
  l.tail = t;
  l.wing = w;
  return l;
}

}  // namespace

// The refactor that shares the slab / fin / resting code with the layouts must not move a
// vertex of the classic airplanes and ships: fingerprints of the code before it (f85b65f).
TEST(AirplaneLayouts, TheClassicGeneratorDrawsWhatItDrew) {
  DatasetRng rng(1);
  const double airplanes[] = {19473.35235, 33409.14627, 68410.06863};
  const std::size_t faces[] = {3942, 5288, 7702};
  for (int i = 0; i < 3; ++i) {
    const LabelledMesh m = random_airplane(rng, 0.004f);
    EXPECT_EQ(m.faces.size(), faces[i]);
    EXPECT_NEAR(mesh_fingerprint(m), airplanes[i], 1e-6 * airplanes[i]) << "airplane " << i;
  }
  EXPECT_NEAR(mesh_fingerprint(random_ship(rng, 0.004f)), 78365.84439, 0.08);
}

TEST(AirplaneLayouts, EveryLayoutHasItsPartsAndRestsOnTheGround) {
  for (EngineMount e : {EngineMount::kUnderWing, EngineMount::kPylon, EngineMount::kRearFuselage,
                        EngineMount::kPropeller})
    for (TailKind t : {TailKind::kConventional, TailKind::kT, TailKind::kV, TailKind::kTwin})
      for (WingHeight w : {WingHeight::kLow, WingHeight::kMid, WingHeight::kHigh}) {
        DatasetRng rng(7);
        const LabelledMesh m = layout_airplane(rng, 0.004f, make_layout(e, t, w));
        const std::string what =
            std::string(engine_mount_name(e)) + "/" + tail_kind_name(t) + "/" + wing_height_name(w);
        EXPECT_EQ(check_mesh(m), "") << what;
        EXPECT_EQ(part_labels(m), (std::set<int>{1, 2, 3, 4})) << what;
        float zmin = 1e9f;
        for (const auto& v : m.vertices) zmin = std::min(zmin, v.z());
        EXPECT_NEAR(zmin, 0, 1e-6) << what;
        EXPECT_GT(m.faces.size(), 2000u) << what;
      }
}

TEST(AirplaneLayouts, EnginesTailsAndWingsGoWhereTheLayoutSays) {
  const auto make = [](AirplaneLayout l) {
    DatasetRng rng(3);
    return layout_airplane(rng, 0.004f, l);
  };
  using E = EngineMount;
  using T = TailKind;
  using W = WingHeight;
  // Rear-fuselage engines sit on the rear third of the body; propeller nacelles reach ahead of
  // the wing.
  {
    const LabelledMesh m = make(make_layout(E::kRearFuselage, T::kT, W::kMid));
    const Extent body = part_extent(m, SegClass::kBody), eng = part_extent(m, SegClass::kEngine);
    const float length = body.hi.x() - body.lo.x();
    EXPECT_LT(0.5f * (eng.lo.x() + eng.hi.x()), body.lo.x() + length / 3);
    EXPECT_GT(eng.lo.z(), 0.0f) << "beside the body, not under it";
    const LabelledMesh p = make(make_layout(E::kPropeller, T::kConventional, W::kMid));
    EXPECT_GT(part_extent(p, SegClass::kEngine).hi.x(), part_extent(p, SegClass::kWing).hi.x());
  }
  // Pylons hang the engines further below the wing than under-wing mounts do.
  const auto gap_below_wing = [](const LabelledMesh& m) {
    return part_extent(m, SegClass::kWing).lo.z() - part_extent(m, SegClass::kEngine).lo.z();
  };
  EXPECT_GT(gap_below_wing(make(make_layout(E::kPylon, T::kConventional, W::kLow))),
            gap_below_wing(make(make_layout(E::kUnderWing, T::kConventional, W::kLow))));
  // High wings sit above low ones on the same body.
  const Extent body =
      part_extent(make(make_layout(E::kUnderWing, T::kConventional, W::kHigh)), SegClass::kBody);
  const Extent high =
      part_extent(make(make_layout(E::kUnderWing, T::kConventional, W::kHigh)), SegClass::kWing);
  const Extent low =
      part_extent(make(make_layout(E::kUnderWing, T::kConventional, W::kLow)), SegClass::kWing);
  EXPECT_GT(high.lo.z(), 0.5f * (body.lo.z() + body.hi.z())) << "a high wing's root above centre";
  EXPECT_LT(low.lo.z(), high.lo.z());
  // A T-tail's stabiliser is at the fin's top: the tail is widest up there; a V tail is wide
  // without a horizontal stabiliser; twin fins stand apart from the centre line.
  const LabelledMesh tt = make(make_layout(E::kUnderWing, T::kT, W::kMid));
  const Extent tail_t = part_extent(tt, SegClass::kTail);
  float top_width = 0;
  for (std::size_t f = 0; f < tt.faces.size(); ++f)
    if (tt.face_labels[f] == static_cast<std::uint8_t>(SegClass::kTail))
      for (std::uint32_t v : tt.faces[f])
        if (tt.vertices[v].z() > tail_t.hi.z() - 0.01f)
          top_width = std::max(top_width, std::fabs(tt.vertices[v].y()));
  EXPECT_GT(top_width, 0.015f) << "stabiliser at the top of the fin";
  const Extent twin =
      part_extent(make(make_layout(E::kUnderWing, T::kTwin, W::kMid)), SegClass::kTail);
  EXPECT_GT(twin.hi.y(), 0.02f);
}

TEST(AirplaneLayouts, DamageAndFoulingChangeTheShapeNotTheLabels) {
  const auto make = [](Damage d, int lumps) {
    AirplaneLayout l;
    l.damage = d;
    l.fouling_lumps = lumps;
    DatasetRng rng(11);
    return layout_airplane(rng, 0.004f, l);
  };
  const LabelledMesh whole = make(Damage::kNone, 0);
  const Extent wing = part_extent(whole, SegClass::kWing);
  const Extent broken = part_extent(make(Damage::kWingTip, 0), SegClass::kWing);
  EXPECT_LT(broken.hi.y() - broken.lo.y(), 0.95f * (wing.hi.y() - wing.lo.y()))
      << "one wing ends short";
  EXPECT_LT(part_extent(make(Damage::kFin, 0), SegClass::kTail).hi.z(),
            part_extent(whole, SegClass::kTail).hi.z())
      << "the fin is gone";
  EXPECT_LT(part_extent(make(Damage::kEngine, 0), SegClass::kEngine).faces,
            part_extent(whole, SegClass::kEngine).faces);
  const LabelledMesh fouled = make(Damage::kNone, 20);
  EXPECT_EQ(check_mesh(fouled), "");
  EXPECT_GT(fouled.faces.size(), whole.faces.size());
  EXPECT_EQ(part_labels(fouled), part_labels(whole)) << "lumps take their part's label";
}

TEST(AirplaneLayouts, TheUnseenMixSharesNoKindWithTheSeenOne) {
  std::string error;
  const AirplaneMix* seen = find_airplane_mix("seen", &error);
  const AirplaneMix* unseen = find_airplane_mix("unseen", &error);
  ASSERT_NE(seen, nullptr);
  ASSERT_NE(unseen, nullptr);
  for (EngineMount e : unseen->engines)
    EXPECT_EQ(std::count(seen->engines.begin(), seen->engines.end(), e), 0);
  for (TailKind t : unseen->tails)
    EXPECT_EQ(std::count(seen->tails.begin(), seen->tails.end(), t), 0);
  for (WingHeight w : unseen->wings)
    EXPECT_EQ(std::count(seen->wings.begin(), seen->wings.end(), w), 0);
  EXPECT_EQ(find_airplane_mix("jumbo", &error), nullptr);
  EXPECT_NE(error.find("\"jumbo\""), std::string::npos) << error;
  // A seed gives the same layout and mesh; a layout draws from the mix's kinds only.
  DatasetRng a(5), b(5);
  const AirplaneLayout la = random_layout(a, *unseen), lb = random_layout(b, *unseen);
  EXPECT_EQ(mesh_fingerprint(layout_airplane(a, 0.004f, la)),
            mesh_fingerprint(layout_airplane(b, 0.004f, lb)));
  DatasetRng r(9);
  for (int i = 0; i < 200; ++i) {
    const AirplaneLayout l = random_layout(r, *seen);
    EXPECT_TRUE(l.engines == EngineMount::kUnderWing || l.engines == EngineMount::kPylon);
    EXPECT_TRUE(l.wing != WingHeight::kHigh);
  }
}

TEST(AirplaneLayouts, HeldOutFamiliesAreTwelveAndTheTrainingMixNeverDrawsOne) {
  // Every kind is held out in some families and trained on in others: a model trained on
  // train_families has seen every part kind, never a held-out airplane.
  echosight::seg::layout_checks::expect_twelve_held_out_families_with_every_kind_in_some(
      [](int e, int w, int t) {
        return held_out_family(static_cast<EngineMount>(e), static_cast<WingHeight>(w),
                               static_cast<TailKind>(t));
      });
  std::string error;
  const AirplaneMix* train = find_airplane_mix("train_families", &error);
  const AirplaneMix* test = find_airplane_mix("held_out_families", &error);
  ASSERT_NE(train, nullptr);
  ASSERT_NE(test, nullptr);
  std::set<std::tuple<int, int, int>> drawn_train, drawn_test;
  DatasetRng r(3);
  for (int i = 0; i < 2000; ++i) {
    const AirplaneLayout a = random_layout(r, *train), b = random_layout(r, *test);
    EXPECT_FALSE(held_out_family(a.engines, a.wing, a.tail));
    EXPECT_TRUE(held_out_family(b.engines, b.wing, b.tail));
    drawn_train.insert({int(a.engines), int(a.wing), int(a.tail)});
    drawn_test.insert({int(b.engines), int(b.wing), int(b.tail)});
  }
  EXPECT_EQ(drawn_train.size(), 36u) << "every training family is drawn";
  EXPECT_EQ(drawn_test.size(), 12u) << "every held-out family is drawn";
}

TEST(AirplaneLayouts, TheDatasetGeneratorTakesAMixAndRefusesAnUnknownOne) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / "echosight_airplane_mix";
  std::filesystem::remove_all(dir);
  DatasetOptions o;
  o.out_dir = dir.string();
  o.objects = 4;
  o.points = 256;
  o.airplanes = "unseen";
  DatasetSummary s = generate_dataset(o, nullptr);
  ASSERT_EQ(s.error, "");
  EXPECT_EQ(s.samples[0] + s.samples[1] + s.samples[2], 16u);
  std::ifstream js(dir / "dataset.json");
  const std::string json((std::istreambuf_iterator<char>(js)), std::istreambuf_iterator<char>());
  EXPECT_NE(json.find("\"airplanes\": \"unseen\""), std::string::npos) << json;
  o.airplanes = "jumbo";
  s = generate_dataset(o, nullptr);
  EXPECT_NE(s.error.find("jumbo"), std::string::npos) << s.error;
  EXPECT_EQ(DatasetOptions{}.airplanes, "classic") << "the shipped datasets' generator by default";
}

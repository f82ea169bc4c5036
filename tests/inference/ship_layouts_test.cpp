// Issue #26 item 1, ships: hull forms, bridge places, what the deck carries, wrecks; the mixes
// that keep a test split's ships out of training; the generators' --ships.
#include "inference/dataset/ship_layouts.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <set>
#include <tuple>

#include "inference/completion/completion_dataset.h"
#include "inference/dataset/dataset_generator.h"
#include "inference/seg_classes.h"
#include "tests/inference/family_mix_checks.h"
#include "tests/inference/labelled_mesh_checks.h"

using namespace echosight::seg;

// Helper names of their own: a unity build joins this file with the airplane layouts' test.
namespace {

using echosight::seg::layout_checks::Extent;
using echosight::seg::layout_checks::mesh_fingerprint;
using echosight::seg::layout_checks::part_extent;

ShipLayout make_ship_layout(HullForm h, BridgePlace b, Topside t,
                            ShipDamage d = ShipDamage::kNone) {
  ShipLayout l;
  l.hull = h;
  l.bridge = b;
  l.topside = t;
  l.damage = d;
  return l;
}

LabelledMesh ship_of(const ShipLayout& l, std::uint64_t seed = 4) {
  DatasetRng rng(seed);
  return layout_ship(rng, 0.004f, l);
}

}  // namespace

TEST(ShipLayouts, EveryLayoutHasHullDeckAndSuperstructureAndRestsOnTheGround) {
  for (int h = 0; h < 4; ++h)
    for (int b = 0; b < 3; ++b)
      for (int t = 0; t < 4; ++t) {
        const ShipLayout l = make_ship_layout(static_cast<HullForm>(h), static_cast<BridgePlace>(b),
                                              static_cast<Topside>(t));
        const LabelledMesh m = ship_of(l);
        const std::string what = std::string(hull_form_name(l.hull)) + "/" +
                                 bridge_place_name(l.bridge) + "/" + topside_name(l.topside);
        EXPECT_EQ(check_mesh(m), "") << what;
        EXPECT_EQ(std::set<int>(m.face_labels.begin(), m.face_labels.end()),
                  (std::set<int>{5, 6, 7}))
            << what;
        float zmin = 1e9f;
        for (const auto& v : m.vertices) zmin = std::min(zmin, v.z());
        EXPECT_NEAR(zmin, 0, 1e-6) << what;
        EXPECT_GT(m.faces.size(), 1500u) << what;
        // 0.15-0.30 m long, as the tank models.
        const Extent hull = part_extent(m, SegClass::kHull);
        EXPECT_GT(hull.hi.x() - hull.lo.x(), 0.14f) << what;
        EXPECT_LT(hull.hi.x() - hull.lo.x(), 0.31f) << what;
      }
}

TEST(ShipLayouts, BridgeHullAndTopsideGoWhereTheLayoutSays) {
  using H = HullForm;
  using B = BridgePlace;
  using T = Topside;
  // The bridge's station: aft behind midships behind forward (same ship otherwise).
  const auto bridge_x = [](B b) {
    const Extent s = part_extent(ship_of(make_ship_layout(H::kMerchant, b, T::kPlain)),
                                 SegClass::kSuperstructure);
    return 0.5f * (s.lo.x() + s.hi.x());
  };
  EXPECT_LT(bridge_x(B::kAft), bridge_x(B::kMidship));
  EXPECT_LT(bridge_x(B::kMidship), bridge_x(B::kForward));
  // A yacht's keel reaches far below its hull's bilge; a barge is flat and wide.
  const LabelledMesh yacht = ship_of(make_ship_layout(H::kSailing, B::kMidship, T::kMasts));
  const Extent yh = part_extent(yacht, SegClass::kHull);
  const Extent yd = part_extent(yacht, SegClass::kDeck);
  EXPECT_GT(yd.lo.z() - yh.lo.z(), 0.08f * (yh.hi.x() - yh.lo.x())) << "keel depth";
  // Its mast stands higher above the deck than the ship is wide.
  const Extent ys = part_extent(yacht, SegClass::kSuperstructure);
  EXPECT_GT(ys.hi.z() - yd.hi.z(), yd.hi.y() - yd.lo.y());
  const LabelledMesh barge = ship_of(make_ship_layout(H::kBarge, B::kForward, T::kCranes));
  const Extent bh = part_extent(barge, SegClass::kHull);
  EXPECT_GT(bh.hi.y() - bh.lo.y(), 0.22f * (bh.hi.x() - bh.lo.x())) << "beamy";
  // Cranes and masts rise above a plain deck's bridge.
  const auto top = [](T t) {
    return part_extent(ship_of(make_ship_layout(H::kMerchant, B::kAft, t)),
                       SegClass::kSuperstructure)
        .faces;
  };
  EXPECT_GT(top(T::kCranes), top(T::kPlain));
  EXPECT_GT(top(T::kFunnels), top(T::kPlain));
  EXPECT_GT(top(T::kMasts), top(T::kPlain));
}

TEST(ShipLayouts, WrecksAreTheSameShipBrokenShortenedOrFlattened) {
  const ShipLayout whole =
      make_ship_layout(HullForm::kMerchant, BridgePlace::kMidship, Topside::kFunnels);
  const LabelledMesh m = ship_of(whole);
  ShipLayout l = whole;
  l.damage = ShipDamage::kBowGone;
  const LabelledMesh bowless = ship_of(l);
  EXPECT_EQ(check_mesh(bowless), "");
  EXPECT_LT(
      part_extent(bowless, SegClass::kHull).hi.x() - part_extent(bowless, SegClass::kHull).lo.x(),
      0.9f * (part_extent(m, SegClass::kHull).hi.x() - part_extent(m, SegClass::kHull).lo.x()));
  l.damage = ShipDamage::kBridgeGone;
  const LabelledMesh flattened = ship_of(l);
  EXPECT_LT(part_extent(flattened, SegClass::kSuperstructure).hi.z(),
            part_extent(m, SegClass::kSuperstructure).hi.z());
  l.damage = ShipDamage::kBrokenInTwo;
  const LabelledMesh broken = ship_of(l);
  EXPECT_EQ(check_mesh(broken), "");
  EXPECT_LT(broken.faces.size(), m.faces.size()) << "the faces across the tear are gone";
  // The fore part lies turned: the hull is wider across than the whole ship's beam.
  EXPECT_GT(
      part_extent(broken, SegClass::kHull).hi.y() - part_extent(broken, SegClass::kHull).lo.y(),
      1.1f * (part_extent(m, SegClass::kHull).hi.y() - part_extent(m, SegClass::kHull).lo.y()));
  // On its side: the deck stands up.
  l.damage = ShipDamage::kNone;
  l.heel_rad = 1.2f;
  const LabelledMesh heeled = ship_of(l);
  const Extent deck = part_extent(heeled, SegClass::kDeck);
  EXPECT_GT(deck.hi.z() - deck.lo.z(), 0.5f * (part_extent(m, SegClass::kDeck).hi.y() -
                                               part_extent(m, SegClass::kDeck).lo.y()));
  l.heel_rad = 0;
  l.fouling_lumps = 20;
  const LabelledMesh fouled = ship_of(l);
  EXPECT_EQ(check_mesh(fouled), "");
  EXPECT_GT(fouled.faces.size(), m.faces.size());
  EXPECT_EQ(std::set<int>(fouled.face_labels.begin(), fouled.face_labels.end()),
            (std::set<int>{5, 6, 7}))
      << "lumps take their part's label";
}

TEST(ShipLayouts, MixesKeepHeldOutShipsOutOfTraining) {
  echosight::seg::layout_checks::expect_twelve_held_out_families_with_every_kind_in_some(
      [](int h, int b, int t) {
        return held_out_ship_family(static_cast<HullForm>(h), static_cast<BridgePlace>(b),
                                    static_cast<Topside>(t));
      });
  std::string error;
  const ShipMix* train = find_ship_mix("train_families", &error);
  const ShipMix* test = find_ship_mix("held_out_families", &error);
  const ShipMix* seen = find_ship_mix("seen", &error);
  const ShipMix* unseen = find_ship_mix("unseen", &error);
  ASSERT_TRUE(train && test && seen && unseen);
  for (HullForm h : unseen->hulls)
    EXPECT_EQ(std::count(seen->hulls.begin(), seen->hulls.end(), h), 0);
  for (BridgePlace b : unseen->bridges)
    EXPECT_EQ(std::count(seen->bridges.begin(), seen->bridges.end(), b), 0);
  for (Topside t : unseen->topsides)
    EXPECT_EQ(std::count(seen->topsides.begin(), seen->topsides.end(), t), 0);
  std::set<std::tuple<int, int, int>> drawn_train, drawn_test;
  int damaged = 0, heeled = 0;
  DatasetRng r(3);
  for (int i = 0; i < 2000; ++i) {
    const ShipLayout a = random_ship_layout(r, *train), b = random_ship_layout(r, *test);
    EXPECT_FALSE(held_out_ship_family(a.hull, a.bridge, a.topside));
    EXPECT_TRUE(held_out_ship_family(b.hull, b.bridge, b.topside));
    drawn_train.insert({int(a.hull), int(a.bridge), int(a.topside)});
    drawn_test.insert({int(b.hull), int(b.bridge), int(b.topside)});
    damaged += a.damage != ShipDamage::kNone;
    heeled += a.heel_rad != 0;
  }
  EXPECT_EQ(drawn_train.size(), 36u);
  EXPECT_EQ(drawn_test.size(), 12u);
  EXPECT_NEAR(damaged / 2000.0, 0.15, 0.03);
  EXPECT_NEAR(heeled / 2000.0, 0.2, 0.03);
  // A seed gives the same ship.
  DatasetRng x(11), y(11);
  EXPECT_EQ(mesh_fingerprint(procedural_ship(x, 0.004f, unseen)),
            mesh_fingerprint(procedural_ship(y, 0.004f, unseen)));
  EXPECT_EQ(find_ship_mix("galleon", &error), nullptr);
  EXPECT_NE(error.find("\"galleon\""), std::string::npos) << error;
  EXPECT_EQ(ship_mix_option("classic", &error), nullptr);
}

TEST(ShipLayouts, BothDatasetGeneratorsTakeAShipMixAndRefuseAnUnknownOne) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "echosight_ship_mix";
  std::filesystem::remove_all(dir);
  DatasetOptions o;
  o.out_dir = dir.string();
  o.objects = 4;
  o.points = 256;
  o.ships = "unseen";
  DatasetSummary s = generate_dataset(o, nullptr);
  ASSERT_EQ(s.error, "");
  std::ifstream js(dir / "dataset.json");
  const std::string json((std::istreambuf_iterator<char>(js)), std::istreambuf_iterator<char>());
  EXPECT_NE(json.find("\"ships\": \"unseen\""), std::string::npos) << json;
  o.ships = "galleon";
  s = generate_dataset(o, nullptr);
  EXPECT_NE(s.error.find("galleon"), std::string::npos) << s.error;
  EXPECT_EQ(DatasetOptions{}.ships, "classic") << "the shipped datasets' generator by default";

  echosight::completion::CompletionDatasetOptions c;
  c.out_dir = (dir / "completion").string();
  c.objects = 2;
  c.ships = "galleon";
  const auto cs = echosight::completion::generate_completion_dataset(c, nullptr);
  EXPECT_NE(cs.error.find("galleon"), std::string::npos) << cs.error;
  // The ship of a mix differs from the classic one drawn from the same stream.
  const ShipMix* all = find_ship_mix("all", nullptr);
  std::uint8_t family = 9;
  echosight::seg::DatasetRng r1(echosight::completion::completion_object_seed(1, 1)),
      r2(echosight::completion::completion_object_seed(1, 1));
  const LabelledMesh classic = dataset_object(c, 1, r1, &family);
  EXPECT_EQ(family, 1);
  const LabelledMesh mixed = dataset_object(c, 1, r2, &family, nullptr, all);
  EXPECT_NE(mesh_fingerprint(classic), mesh_fingerprint(mixed));
  std::filesystem::remove_all(dir);
}

// Real data, recorded by others: the PLUS toolkit's tracked freehand sweep over an fCal N-wire
// phantom. The whole pipeline (mha reader -> synchronizer -> echo filter -> back-projector ->
// voxel map) with PLUS's own Image -> Probe calibration must put the wire echoes on the wires:
// the six wire segments of the phantom definition, mapped by its PhantomToPhantomReference
// registration, in the Reference frame the poses are expressed in. A wrong link in the
// calibration chain (units, transform direction, pose composition) moves the echoes by
// centimetres, which the negative control below shows.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <vector>

#include "pipeline/apps/source_factory.h"
#include "pipeline/config/config.h"
#include "pipeline/config/plus_config_xml.h"
#include "pipeline/graph/pipeline.h"
#include "tests/unit/example_config.h"

using namespace echosight;

namespace {

const std::string kData = ECHOSIGHT_DATA_DIR "/plus/";

struct Wire {
  Eigen::Vector3d a, b;  // mm, Reference frame
};

Eigen::Vector3d parse3(const std::string& s) {
  std::istringstream in(s);
  Eigen::Vector3d v;
  in >> v.x() >> v.y() >> v.z();
  return v;
}

// The definition's PhantomToPhantomReference registration.
Eigen::Matrix4d phantom_to_reference_of(const PlusConfigXml& xml) {
  const PlusConfigXml::Element* reg = xml.find_element("Registration");
  EXPECT_NE(reg, nullptr);
  std::istringstream m(*reg->attribute("MatrixValue"));
  Eigen::Matrix4d phantom_to_reference;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m >> phantom_to_reference(r, c);
  return phantom_to_reference;
}

std::vector<Wire> wires_in_reference(const PlusConfigXml& xml) {
  const Eigen::Matrix4d phantom_to_reference = phantom_to_reference_of(xml);
  std::vector<Wire> w;
  for (const auto& e : xml.elements()) {
    if (e.name != "Wire") continue;
    const Eigen::Vector3d a = parse3(*e.attribute("EndPointFront")),
                          b = parse3(*e.attribute("EndPointBack"));
    w.push_back({(phantom_to_reference * a.homogeneous()).head<3>(),
                 (phantom_to_reference * b.homogeneous()).head<3>()});
  }
  return w;
}

double distance_to_wires(const Eigen::Vector3d& p, const std::vector<Wire>& wires) {
  double best = 1e9;
  for (const Wire& w : wires) {
    const Eigen::Vector3d ab = w.b - w.a;
    const double t = std::clamp((p - w.a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
    best = std::min(best, (w.a + t * ab - p).norm());
  }
  return best;
}

// The phantom's two plates, which the wires are strung between: the planes of the wires'
// EndPointFront and EndPointBack (phantom y = 0 and 40 mm), as wide as the phantom's landmarks
// (x from -25 to 95 mm). The definition gives no height, so the planes are unbounded in z.
struct Plates {
  Eigen::Matrix4d reference_to_phantom;
  double y_front = 0, y_back = 0, x_min = 0, x_max = 0;
};

Plates plates_of(const PlusConfigXml& xml) {
  Plates p;
  p.reference_to_phantom = phantom_to_reference_of(xml).inverse();
  p.y_front = 1e9, p.y_back = -1e9, p.x_min = 1e9, p.x_max = -1e9;
  for (const auto& e : xml.elements()) {
    if (e.name == "Wire") {
      p.y_front = std::min(p.y_front, parse3(*e.attribute("EndPointFront")).y());
      p.y_back = std::max(p.y_back, parse3(*e.attribute("EndPointBack")).y());
    } else if (e.name == "Landmark") {
      const double x = parse3(*e.attribute("Position")).x();
      p.x_min = std::min(p.x_min, x);
      p.x_max = std::max(p.x_max, x);
    }
  }
  return p;
}

double distance_to_plates(const Eigen::Vector3d& reference_mm, const Plates& p) {
  const Eigen::Vector3d q = (p.reference_to_phantom * reference_mm.homogeneous()).head<3>();
  const double dx = std::max({p.x_min - q.x(), q.x() - p.x_max, 0.0});
  const double dy = std::min(std::fabs(q.y() - p.y_front), std::fabs(q.y() - p.y_back));
  return std::hypot(dx, dy);
}

struct Fit {
  std::size_t voxels = 0;
  std::uint64_t used = 0;
  double median_mm = 0, within_3mm = 0;
  double within_3mm_of_phantom = 0;  // of a wire or a plate
  std::vector<int> per_wire;         // output voxels within 3 mm of each wire (nearest wire)
};

Fit run(Config cfg, const std::vector<Wire>& wires, const Plates* plates = nullptr) {
  cfg.frames.path = kData + "NwirePhantomFreehand.igs.mha";
  cfg.poses.path = cfg.frames.path;
  Sources src = make_sources(cfg);
  Pipeline p(cfg, std::move(src.frames), std::move(src.poses), false, false);
  p.start();
  p.join();
  Fit f;
  f.used = p.frame_totals().used;
  std::vector<double> d;
  std::size_t on_phantom = 0;
  for (const Voxel& v : p.output_voxels()) {  // what cloud.ply holds
    const Eigen::Vector3d q = 1e3 * Eigen::Vector3d(v.mean[0], v.mean[1], v.mean[2]);
    d.push_back(distance_to_wires(q, wires));
    if (d.back() < 3.0 || (plates && distance_to_plates(q, *plates) < 3.0)) ++on_phantom;
    f.per_wire.resize(wires.size());
    for (std::size_t w = 0; w < wires.size(); ++w)
      if (distance_to_wires(q, {wires[w]}) == d.back() && d.back() < 3.0) ++f.per_wire[w];
  }
  f.voxels = d.size();
  if (d.empty()) return f;
  f.within_3mm_of_phantom = static_cast<double>(on_phantom) / d.size();
  std::sort(d.begin(), d.end());
  f.median_mm = d[d.size() / 2];
  f.within_3mm =
      static_cast<double>(std::lower_bound(d.begin(), d.end(), 3.0) - d.begin()) / d.size();
  return f;
}

// The shipped example, with its data paths pointed at wherever this build found the data.
Config nwire_config() {
  ConfigResult r = load_config(example_with_data_dir("plus-nwire.toml"));
  for (const auto& e : r.errors) ADD_FAILURE() << e;
  return r.config;
}

}  // namespace

TEST(PlusNwireRealData, WireEchoesLieOnThePhantomsWires) {
  const PlusConfigXml xml = PlusConfigXml::load(
      kData + "PlusDeviceSet_NwirePhantomFreehand_vtkVolumeReconstructorTest2.xml");
  const std::vector<Wire> wires = wires_in_reference(xml);
  ASSERT_EQ(wires.size(), 6u);
  const Plates plates = plates_of(xml);
  ASSERT_EQ(plates.y_front, 0.0);
  ASSERT_EQ(plates.y_back, 40.0);
  const Fit f = run(nwire_config(), wires, &plates);
  std::printf(
      "N-wire: %llu frames used, %zu voxels, median distance to the wires %.2f mm, %.1f%% within 3 "
      "mm, %.1f%% within 3 mm of a wire or a plate\n",
      static_cast<unsigned long long>(f.used), f.voxels, f.median_mm, 100 * f.within_3mm,
      100 * f.within_3mm_of_phantom);
  EXPECT_EQ(f.used, 97u) << "every frame of the recording has wire echoes";
  EXPECT_GT(f.voxels, 300u);
  // README.md's figures: median 0.71 mm, 89.4 % within 3 mm of the wires (evidence map,
  // 2026-12-24; 0.72 / 89.6 % with every voxel output), 100 % within 3 mm of a wire or a plate:
  // the rest is the back plate's echo (docs/accuracy.md). The pipeline is deterministic on a
  // recording, so the bounds sit just beyond them.
  EXPECT_LT(f.median_mm, 0.8);
  EXPECT_GT(f.within_3mm, 0.88);
  EXPECT_GE(f.within_3mm_of_phantom, 0.995);
}

// Issue #22: the evidence map's carving must not eat thin structures: every wire keeps its
// voxels (against the same run with the map off), with the example's clear-water settings
// (carving, no cues); with the turbid-water profile for a single sweep (the shadow cue,
// threshold 0.5, clusters of 5, 1 mm carve radius: systemd/examples/turbid-water.toml with
// min_persistent = 0, as that file says for a scan that sees each place once) every wire is still
// there, with fewer voxels. The whole profile's persistence cue asks for a second look that this
// one sweep does not give: wires 0, 1 and 4 keep their voxels, 2, 3 and 5 are left out as
// transient (docs/accuracy.md); the test holds that split, so a cost beyond it shows.
TEST(PlusNwireRealData, TheEvidenceMapKeepsEveryWire) {
  const PlusConfigXml xml = PlusConfigXml::load(
      kData + "PlusDeviceSet_NwirePhantomFreehand_vtkVolumeReconstructorTest2.xml");
  const std::vector<Wire> wires = wires_in_reference(xml);
  Config on = nwire_config();
  ASSERT_TRUE(on.voxel.occupancy.enabled) << "the shipped example runs the evidence map";
  Config off = on;
  off.voxel.occupancy.enabled = false;
  const ConfigResult profile =
      load_config(ECHOSIGHT_SOURCE_DIR "/systemd/examples/turbid-water.toml");
  ASSERT_TRUE(profile.errors.empty()) << profile.errors[0];
  Config survey = on;
  survey.echo.look_past_grey = profile.config.echo.look_past_grey;
  survey.voxel.occupancy = profile.config.voxel.occupancy;
  ASSERT_GT(survey.echo.look_past_grey, 0) << "the profile turns the cues on";
  ASSERT_GT(survey.voxel.occupancy.min_cluster, 1);
  ASSERT_GT(survey.voxel.occupancy.min_persistent, 0);
  Config turbid = survey;
  turbid.voxel.occupancy.min_persistent = 0;
  const Fit a = run(on, wires), b = run(off, wires), t = run(turbid, wires), s = run(survey, wires);
  ASSERT_EQ(s.per_wire.size(), wires.size());
  std::printf("whole profile (persistence on): %zu voxels, median %.2f mm, %.1f%% within 3 mm\n",
              s.voxels, s.median_mm, 100 * s.within_3mm);
  for (std::size_t w = 0; w < wires.size(); ++w) {
    std::printf("wire %zu: %d voxels with the whole profile\n", w, s.per_wire[w]);
    if (w == 0 || w == 1 || w == 4) {
      EXPECT_GE(s.per_wire[w], 0.4 * b.per_wire[w]) << "wire " << w << " lost to the cues";
    }
  }
  EXPECT_LT(s.median_mm, 0.8);
  EXPECT_GT(s.within_3mm, 0.85);
  ASSERT_EQ(t.per_wire.size(), wires.size());
  std::printf(
      "single-sweep profile (persistence off): %zu voxels, median %.2f mm, %.1f%% within 3 mm\n",
      t.voxels, t.median_mm, 100 * t.within_3mm);
  for (std::size_t w = 0; w < wires.size(); ++w) {
    std::printf("wire %zu: %d voxels with the single-sweep profile\n", w, t.per_wire[w]);
    EXPECT_GE(t.per_wire[w], 0.4 * b.per_wire[w]) << "wire " << w << " lost to the cues";
  }
  EXPECT_LT(t.median_mm, 0.8);
  EXPECT_GT(t.within_3mm, 0.85);
  ASSERT_EQ(a.per_wire.size(), wires.size());
  ASSERT_EQ(b.per_wire.size(), wires.size());
  for (std::size_t w = 0; w < wires.size(); ++w) {
    std::printf("wire %zu: %d voxels within 3 mm with carving, %d without\n", w, a.per_wire[w],
                b.per_wire[w]);
    EXPECT_GT(b.per_wire[w], 5) << "wire " << w << " is seen at all";
    EXPECT_GE(a.per_wire[w], 0.85 * b.per_wire[w]) << "wire " << w << " lost to carving";
  }
  EXPECT_LT(a.median_mm, 0.8);
  EXPECT_GT(a.within_3mm, 0.88);
}

TEST(PlusNwireRealData, NegativeControlAWrongCalibrationMissesTheWires) {
  const PlusConfigXml xml = PlusConfigXml::load(
      kData + "PlusDeviceSet_NwirePhantomFreehand_vtkVolumeReconstructorTest2.xml");
  const std::vector<Wire> wires = wires_in_reference(xml);
  Config cfg = nwire_config();
  // A classic mistake: the image's x and y axes swapped in the calibration (a transposed
  // pixel index). The cloud still forms, only in the wrong place.
  const Eigen::Vector4d c0 = cfg.image_to_probe.matrix().col(0);
  cfg.image_to_probe.matrix().col(0) = cfg.image_to_probe.matrix().col(1);
  cfg.image_to_probe.matrix().col(1) = c0;
  const Plates plates = plates_of(xml);
  const Fit f = run(cfg, wires, &plates);
  std::printf(
      "N-wire, x/y swapped: median %.2f mm, %.1f%% within 3 mm, %.1f%% of a wire or a plate\n",
      f.median_mm, 100 * f.within_3mm, 100 * f.within_3mm_of_phantom);
  EXPECT_GT(f.voxels, 300u);
  EXPECT_LT(f.within_3mm, 0.3) << "the check must be able to fail";
  EXPECT_LT(f.within_3mm_of_phantom, 0.5) << "the plates' planes do not catch a misplaced cloud";
}

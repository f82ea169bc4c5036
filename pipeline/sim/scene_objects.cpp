#include "pipeline/sim/scene_objects.h"

#include <cmath>

#include "pipeline/geometry/angles.h"

namespace echosight {

const char* part_label_name(int label) {
  switch (label) {
    case kLabelNone:
      return "none";
    case kLabelBody:
      return "body";
    case kLabelWing:
      return "wing";
    case kLabelTail:
      return "tail";
    case kLabelEngine:
      return "engine";
    case kLabelHull:
      return "hull";
    case kLabelDeck:
      return "deck";
    case kLabelSuperstructure:
      return "superstructure";
    case kLabelFunnel:
      return "funnel";
    default:
      return "?";
  }
}

namespace {

// Builds primitives given in the object frame, scaled by k, into the base frame.
struct Placer {
  Eigen::Isometry3d to_base;
  double k;
  std::vector<SdfPrimitive>* out;

  Eigen::Vector3d p(double x, double y, double z) const {
    return to_base * (k * Eigen::Vector3d(x, y, z));
  }
  void capsule(Eigen::Vector3d a, Eigen::Vector3d b, double r, std::uint8_t label) const {
    out->push_back(
        SdfPrimitive::capsule(p(a.x(), a.y(), a.z()), p(b.x(), b.y(), b.z()), k * r, label));
  }
  void cone(Eigen::Vector3d a, double ra, Eigen::Vector3d b, double rb, std::uint8_t label) const {
    out->push_back(SdfPrimitive::round_cone(p(a.x(), a.y(), a.z()), k * ra, p(b.x(), b.y(), b.z()),
                                            k * rb, label));
  }
  // Box of outer size (sx, sy, sz) around c, rotated by rot (object frame), edges rounded by r.
  void box(Eigen::Vector3d c, const Eigen::Matrix3d& rot, Eigen::Vector3d size, double r,
           std::uint8_t label) const {
    out->push_back(SdfPrimitive::round_box(p(c.x(), c.y(), c.z()), to_base.linear() * rot,
                                           0.5 * k * size, k * r, label));
  }
};

Eigen::Matrix3d rz(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}
Eigen::Matrix3d rx(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()).toRotationMatrix();
}
Eigen::Matrix3d ry(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).toRotationMatrix();
}

}  // namespace

void add_airplane(const Eigen::Isometry3d& object_to_base, double length_m,
                  std::vector<SdfPrimitive>* out) {
  const Placer P{object_to_base, length_m / 0.175, out};
  using V = Eigen::Vector3d;
  const double rf = 0.011;  // fuselage radius
  // Body: nose + cabin capsule, tapering tail cone rising to the tail.
  P.capsule(V(-0.030, 0, rf), V(0.075, 0, rf), rf, kLabelBody);
  P.cone(V(-0.030, 0, rf), rf, V(-0.085, 0, rf + 0.007), 0.004, kLabelBody);
  // Wings: 34 mm chord, 78 mm each, 6 mm thick, swept back 14 degrees, 5 degrees dihedral,
  // root inside the fuselage at mid-height.
  const double sweep = 14 * kDeg, dihedral = 5 * kDeg, half_span = 0.039;
  for (int side : {-1, 1}) {
    const double s = side;
    const V centre(0.004 - half_span * std::sin(sweep), s * (0.006 + half_span * std::cos(sweep)),
                   0.0075 + half_span * std::sin(dihedral));
    P.box(centre, rz(s * sweep) * rx(s * dihedral), V(0.034, 2 * half_span, 0.006), 0.0025,
          kLabelWing);
  }
  // Engines: nacelles under the wings, their bottoms level with the fuselage's.
  for (int side : {-1, 1})
    P.capsule(V(0.030, side * 0.036, 0.0051), V(0.006, side * 0.036, 0.0051), 0.0048, kLabelEngine);
  // Tail: swept fin on the tail cone, tailplane through it.
  P.box(V(-0.071, 0, 0.031), ry(-30 * kDeg), V(0.026, 0.0036, 0.026), 0.0012, kLabelTail);
  P.box(V(-0.078, 0, 0.0175), Eigen::Matrix3d::Identity(), V(0.018, 0.054, 0.0032), 0.0012,
        kLabelTail);
}

void add_ship(const Eigen::Isometry3d& object_to_base, double length_m,
              std::vector<SdfPrimitive>* out) {
  const Placer P{object_to_base, length_m / 0.12, out};
  using V = Eigen::Vector3d;
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  P.box(V(-0.004, 0, 0.013), I, V(0.104, 0.034, 0.026), 0.006, kLabelHull);   // hull
  P.cone(V(0.040, 0, 0.014), 0.012, V(0.056, 0, 0.017), 0.004, kLabelHull);   // bow
  P.box(V(-0.006, 0, 0.0265), I, V(0.088, 0.028, 0.003), 0.001, kLabelDeck);  // deck plate
  P.box(V(-0.012, 0, 0.035), I, V(0.032, 0.020, 0.016), 0.002, kLabelSuperstructure);
  P.capsule(V(-0.016, 0, 0.043), V(-0.016, 0, 0.053), 0.004, kLabelFunnel);
}

}  // namespace echosight

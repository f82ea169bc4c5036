#include "inference/dataset/scene.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <unordered_set>

#include "inference/dataset/augment.h"
#include "inference/fps.h"
#include "inference/seg_classes.h"

namespace echosight::seg {

namespace {
constexpr auto kNone = static_cast<std::uint8_t>(SegClass::kNone);

std::uint64_t cell_key(float x, float y, float cell) {
  const auto ix = static_cast<std::int64_t>(std::floor(x / cell)) + (1 << 30);
  const auto iy = static_cast<std::int64_t>(std::floor(y / cell)) + (1 << 30);
  return (static_cast<std::uint64_t>(ix) << 32) ^ static_cast<std::uint64_t>(iy);
}
}  // namespace

std::string_view scene_variant_name(SceneVariant v) noexcept {
  switch (v) {
    case SceneVariant::kComplete:
      return "complete";
    case SceneVariant::kSliced:
      return "sliced";
    case SceneVariant::kOneSide:
      return "one_side";
    case SceneVariant::kBuried:
      return "buried";
    case SceneVariant::kScan:
      return "scan";
  }
  return "?";
}

LabelledCloud make_scene(const LabelledMesh& object, SceneVariant variant, DatasetRng& rng) {
  LabelledCloud obj = face_centroids(object);
  // Pose on the bed: heading, a roll for wrecks, then lowest point on z = 0.
  float lo[3] = {1e30f, 1e30f, 1e30f}, hi[3] = {-1e30f, -1e30f, -1e30f};
  const Eigen::Matrix3f rot =
      (Eigen::AngleAxisf(rng.uniform(0, 6.2831853f), Eigen::Vector3f::UnitZ()) *
       Eigen::AngleAxisf(rng.uniform(-0.35f, 0.35f), Eigen::Vector3f::UnitX()) *
       Eigen::AngleAxisf(rng.uniform(-0.1f, 0.1f), Eigen::Vector3f::UnitY()))
          .toRotationMatrix();
  for (auto& p : obj.points) p = rot * p;
  for (const auto& p : obj.points)
    for (int a = 0; a < 3; ++a) lo[a] = std::min(lo[a], p[a]), hi[a] = std::max(hi[a], p[a]);
  for (auto& p : obj.points) p.z() -= lo[2];
  const float height = hi[2] - lo[2];
  const float length = std::max(hi[0] - lo[0], hi[1] - lo[1]);

  if (variant == SceneVariant::kBuried) obj = bury(obj, rng.uniform(0.2f, 0.5f) * height);
  if (variant == SceneVariant::kSliced)
    obj = keep_half_space(obj, centroid(obj), random_direction(rng));

  // Seabed within `margin` of the footprint (cells of the margin's size, 3x3 neighbourhood).
  const float margin = length * rng.uniform(0.03f, 0.08f);
  std::unordered_set<std::uint64_t> footprint;
  for (const auto& p : obj.points) footprint.insert(cell_key(p.x(), p.y(), margin));
  const float spacing = 0.004f;
  const float amp = rng.uniform(0.001f, 0.005f);
  const float k1 = rng.uniform(20, 80), k2 = rng.uniform(20, 80), ph = rng.uniform(0, 6.28f);
  LabelledCloud scene;
  // Bounded and always moving: objects are at most kMaxDatasetObjectM across (mesh_file.h;
  // the procedural ones far less), where a float still advances by 4 mm. Kept as float steps:
  // the shipped weights' datasets are these very points.
  for (float x = lo[0] - margin; x <= hi[0] + margin; x += spacing)
    for (float y = lo[1] - margin; y <= hi[1] + margin; y += spacing) {
      const float jx = x + rng.uniform(-0.4f, 0.4f) * spacing;
      const float jy = y + rng.uniform(-0.4f, 0.4f) * spacing;
      bool near = false;
      for (int dx = -1; dx <= 1 && !near; ++dx)
        for (int dy = -1; dy <= 1 && !near; ++dy)
          near = footprint.count(cell_key(jx + dx * margin, jy + dy * margin, margin)) != 0;
      if (!near) continue;
      const float z =
          amp * (std::sin(k1 * jx + ph) * std::cos(k2 * jy)) + rng.uniform(-0.3f, 0.3f) * amp;
      scene.push({jx, jy, z}, kNone);
    }
  // Rocks: small blobs on the bed.
  const int rocks = rng.integer(0, 5);
  for (int r = 0; r < rocks; ++r) {
    const Eigen::Vector3f c(rng.uniform(lo[0], hi[0]), rng.uniform(lo[1], hi[1]), 0);
    const float rad = rng.uniform(0.004f, 0.012f);
    const int n = static_cast<int>(12.566f * rad * rad / (0.5f * spacing * spacing));
    for (int i = 0; i < n; ++i) {
      Eigen::Vector3f d = random_direction(rng);
      d.z() = std::fabs(d.z());
      scene.push(c + rad * d, kNone);
    }
  }
  scene.append(obj);

  if (variant == SceneVariant::kOneSide) {
    const float el = rng.uniform(0.61f, 1.4f), az = rng.uniform(0, 6.2831853f);
    const Eigen::Vector3f dir(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az),
                              std::sin(el));
    const Eigen::Vector3f look = centroid(obj);
    const Eigen::Vector3f view = look + rng.uniform(2.0f, 4.0f) * length * dir;
    scene = keep_visible_from(scene, view, look, 0.006f, 0.004f);
  }

  // Noise points in the scene's box.
  const auto noise =
      static_cast<int>(rng.uniform(0.002f, 0.01f) * static_cast<float>(scene.size()));
  for (int i = 0; i < noise; ++i)
    scene.push({rng.uniform(lo[0] - margin, hi[0] + margin),
                rng.uniform(lo[1] - margin, hi[1] + margin), rng.uniform(0, 1.3f * height)},
               kNone);
  add_gaussian_noise(scene, length * rng.uniform(0.003f, 0.01f), rng);
  return scene;
}

void normalise_cloud(float* xyz, std::size_t n, float centre[3], float* scale) noexcept {
  double s[3] = {0, 0, 0};
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t a = 0; a < 3; ++a) s[a] += xyz[3 * i + a];
  for (std::size_t a = 0; a < 3; ++a)
    centre[a] = n ? static_cast<float>(s[a] / static_cast<double>(n)) : 0.0f;
  float r2 = 0;
  for (std::size_t i = 0; i < n; ++i) {
    float q = 0;
    for (std::size_t a = 0; a < 3; ++a) {
      xyz[3 * i + a] -= centre[a];
      q += xyz[3 * i + a] * xyz[3 * i + a];
    }
    r2 = std::max(r2, q);
  }
  *scale = r2 > 0 ? std::sqrt(r2) : 1.0f;
  for (std::size_t i = 0; i < 3 * n; ++i) xyz[i] /= *scale;
}

bool sample_cloud(const LabelledCloud& scene, std::size_t points, DatasetRng& rng,
                  SampledCloud* out) {
  if (scene.size() < points) return false;
  std::vector<float> xyz(3 * scene.size());
  for (std::size_t i = 0; i < scene.size(); ++i)
    for (int a = 0; a < 3; ++a) xyz[3 * i + static_cast<std::size_t>(a)] = scene.points[i][a];
  std::vector<std::uint32_t> picks(points);
  FarthestPointSampler fps(scene.size());
  const auto start = static_cast<std::size_t>(rng.unit() * static_cast<double>(scene.size()));
  if (!fps.sample(xyz.data(), scene.size(), points, start, picks.data())) return false;
  out->xyz.resize(3 * points);
  out->labels.resize(points);
  for (std::size_t j = 0; j < points; ++j) {
    for (std::size_t a = 0; a < 3; ++a) out->xyz[3 * j + a] = xyz[3 * picks[j] + a];
    out->labels[j] = scene.labels[picks[j]];
  }
  normalise_cloud(out->xyz.data(), points, out->centre, &out->scale);
  return true;
}

}  // namespace echosight::seg

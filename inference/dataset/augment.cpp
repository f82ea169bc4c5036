#include "inference/dataset/augment.h"

#include <Eigen/Geometry>
#include <cmath>
#include <unordered_map>

namespace echosight::seg {

void add_gaussian_noise(LabelledCloud& cloud, float sigma, DatasetRng& rng) {
  for (auto& p : cloud.points)
    p += sigma * Eigen::Vector3f(rng.normal(), rng.normal(), rng.normal());
}

LabelledCloud keep_half_space(const LabelledCloud& cloud, const Eigen::Vector3f& point_on_plane,
                              const Eigen::Vector3f& normal) {
  LabelledCloud out;
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if ((cloud.points[i] - point_on_plane).dot(normal) >= 0)
      out.push(cloud.points[i], cloud.labels[i]);
  return out;
}

Eigen::Vector3f random_direction(DatasetRng& rng) {
  const float z = rng.uniform(-1, 1), a = rng.uniform(0, 6.2831853f);
  const float s = std::sqrt(std::max(0.0f, 1 - z * z));
  return {s * std::cos(a), s * std::sin(a), z};
}

LabelledCloud keep_visible_from(const LabelledCloud& cloud, const Eigen::Vector3f& viewpoint,
                                const Eigen::Vector3f& target, float bin_rad,
                                float depth_tolerance) {
  const Eigen::Vector3f f = (target - viewpoint).normalized();
  const Eigen::Vector3f helper =
      std::fabs(f.z()) < 0.9f ? Eigen::Vector3f::UnitZ() : Eigen::Vector3f::UnitX();
  const Eigen::Vector3f e1 = f.cross(helper).normalized(), e2 = f.cross(e1);
  std::vector<std::uint64_t> key(cloud.size());
  std::vector<float> range(cloud.size(), -1.0f);
  std::unordered_map<std::uint64_t, float> nearest;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f d = cloud.points[i] - viewpoint;
    const float ahead = d.dot(f);
    if (ahead <= 0) continue;
    range[i] = d.norm();
    const auto iu = static_cast<std::int64_t>(std::floor(d.dot(e1) / ahead / bin_rad)) + (1 << 20);
    const auto iv = static_cast<std::int64_t>(std::floor(d.dot(e2) / ahead / bin_rad)) + (1 << 20);
    key[i] = (static_cast<std::uint64_t>(iu) << 32) | static_cast<std::uint64_t>(iv);
    auto [it, fresh] = nearest.try_emplace(key[i], range[i]);
    if (!fresh && range[i] < it->second) it->second = range[i];
  }
  LabelledCloud out;
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (range[i] >= 0 && range[i] <= nearest[key[i]] + depth_tolerance)
      out.push(cloud.points[i], cloud.labels[i]);
  return out;
}

LabelledCloud bury(const LabelledCloud& cloud, float depth) {
  LabelledCloud out;
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (cloud.points[i].z() >= depth)
      out.push(cloud.points[i] - Eigen::Vector3f(0, 0, depth), cloud.labels[i]);
  return out;
}

Eigen::Vector3f centroid(const LabelledCloud& cloud) {
  Eigen::Vector3d s = Eigen::Vector3d::Zero();
  for (const auto& p : cloud.points) s += p.cast<double>();
  return cloud.size() ? Eigen::Vector3f((s / static_cast<double>(cloud.size())).cast<float>())
                      : Eigen::Vector3f::Zero();
}

}  // namespace echosight::seg

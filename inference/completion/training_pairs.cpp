#include "inference/completion/training_pairs.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numeric>

#include "inference/completion/projection.h"
#include "inference/dataset/augment.h"

namespace echosight::completion {

std::vector<Eigen::Vector3f> sample_surface(const seg::LabelledMesh& mesh, std::size_t n,
                                            seg::DatasetRng& rng) {
  std::vector<double> cum(mesh.faces.size());
  double total = 0;
  for (std::size_t i = 0; i < mesh.faces.size(); ++i) {
    const auto& f = mesh.faces[i];
    const Eigen::Vector3f e1 = mesh.vertices[f[1]] - mesh.vertices[f[0]];
    const Eigen::Vector3f e2 = mesh.vertices[f[2]] - mesh.vertices[f[0]];
    total += 0.5 * static_cast<double>(e1.cross(e2).norm());
    cum[i] = total;
  }
  std::vector<Eigen::Vector3f> out;
  if (!(total > 0)) return out;
  out.reserve(n);
  for (std::size_t k = 0; k < n; ++k) {
    const double t = rng.unit() * total;
    const std::size_t i = std::min<std::size_t>(
        static_cast<std::size_t>(std::upper_bound(cum.begin(), cum.end(), t) - cum.begin()),
        cum.size() - 1);
    const auto& f = mesh.faces[i];
    float u = static_cast<float>(rng.unit()), v = static_cast<float>(rng.unit());
    if (u + v > 1) {
      u = 1 - u;
      v = 1 - v;
    }
    out.push_back(mesh.vertices[f[0]] + u * (mesh.vertices[f[1]] - mesh.vertices[f[0]]) +
                  v * (mesh.vertices[f[2]] - mesh.vertices[f[0]]));
  }
  return out;
}

PairResult make_training_pair(const seg::LabelledMesh& mesh_in, std::size_t input_points,
                              const ViewRig& rig, const PairOptions& o, seg::DatasetRng& rng) {
  PairResult res;
  seg::LabelledMesh mesh = mesh_in;
  if (o.turn) {
    const Eigen::Matrix3f r =
        Eigen::AngleAxisf(rng.uniform(0.0f, 6.2831853f), Eigen::Vector3f::UnitZ())
            .toRotationMatrix();
    for (auto& v : mesh.vertices) v = r * v;
  }
  std::vector<Eigen::Vector3f> dense = sample_surface(mesh, o.dense_points, rng);
  if (dense.empty()) {
    res.error = "mesh has no surface area";
    return res;
  }
  Eigen::Vector3f lo = dense[0], hi = dense[0], centroid = Eigen::Vector3f::Zero();
  for (const auto& p : dense) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
    centroid += p;
  }
  centroid /= static_cast<float>(dense.size());
  Eigen::Vector3f cut = Eigen::Vector3f::Zero();
  if (o.slice) {
    cut = seg::random_direction(rng);
    std::erase_if(dense, [&](const Eigen::Vector3f& p) { return (p - centroid).dot(cut) < 0; });
  }
  // A lopsided cut can leave fewer than N points: top up from the same half.
  for (int round = 0; round < 16 && dense.size() < input_points; ++round)
    for (const Eigen::Vector3f& p : sample_surface(mesh, o.dense_points, rng))
      if ((p - centroid).dot(cut) >= 0) dense.push_back(p);
  const float sigma = o.shift * (hi - lo).norm();
  for (auto& p : dense)
    for (int a = 0; a < 3; ++a) p[a] += sigma * rng.normal();
  if (dense.size() < input_points) {
    res.error = "only " + std::to_string(dense.size()) + " surface points on the sliced half, " +
                std::to_string(input_points) + " wanted";
    return res;
  }
  // Partial Fisher-Yates: the first N of a seeded shuffle.
  std::vector<std::uint32_t> idx(dense.size());
  std::iota(idx.begin(), idx.end(), 0u);
  for (std::size_t i = 0; i < input_points; ++i) {
    const std::size_t j =
        i + static_cast<std::size_t>(rng.unit() * static_cast<double>(idx.size() - i));
    std::swap(idx[i], idx[std::min(j, idx.size() - 1)]);
  }
  TrainingPair& tp = res.pair;
  tp.input.resize(input_points);
  Eigen::Vector3f ilo = dense[idx[0]], ihi = dense[idx[0]];
  for (std::size_t i = 0; i < input_points; ++i) {
    tp.input[i] = dense[idx[i]];
    ilo = ilo.cwiseMin(tp.input[i]);
    ihi = ihi.cwiseMax(tp.input[i]);
  }
  tp.centre = 0.5f * (ilo + ihi);
  tp.scale = std::max((ihi - ilo).norm(), 1e-9f);  // 2 x half-diagonal
  for (auto& p : tp.input) p = (p - tp.centre) / tp.scale;
  for (auto& v : mesh.vertices) v = (v - tp.centre) / tp.scale;
  ProjectionStats st;
  tp.truth = project_mesh(rig, mesh.vertices, mesh.faces, &st);
  tp.truth_dropped = st.dropped;
  return res;
}

}  // namespace echosight::completion

#include "inference/dataset/scan_samples.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "inference/dataset/dataset_file.h"
#include "inference/eval/truth_labels.h"
#include "inference/seg_classes.h"
#include "pipeline/eval/ply_points.h"
#include "pipeline/sim/scene_objects.h"

namespace echosight::seg {

ScanCrop crop_scan(const std::string& scan_dir, const ScanCropOptions& o, DatasetRng& rng) {
  ScanCrop r;
  std::vector<TruthPoint> cloud, truth;
  try {
    cloud = read_ply_points(scan_dir + "/cloud.ply");
    truth = read_ply_points(scan_dir + "/truth_surface.ply");
  } catch (const std::exception& e) {
    r.error = e.what();
    return r;
  }
  r.cloud_voxels = cloud.size();
  // The object: every truth sample with a part label (the bed and walls are 'none').
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e30), hi = -lo;
  std::size_t object_samples = 0;
  for (const TruthPoint& t : truth) {
    if (t.label == kLabelNone) continue;
    lo = lo.cwiseMin(t.position);
    hi = hi.cwiseMax(t.position);
    ++object_samples;
  }
  if (object_samples == 0) {
    r.error = scan_dir + "/truth_surface.ply: no labelled object sample (not a scan of an object?)";
    return r;
  }
  const double margin = std::max(0.01, o.margin * std::max(hi.x() - lo.x(), hi.y() - lo.y()));
  lo -= Eigen::Vector3d::Constant(margin);
  hi += Eigen::Vector3d::Constant(margin);
  std::vector<Eigen::Vector3d> crop;
  for (const TruthPoint& v : cloud)
    if ((v.position.array() >= lo.array()).all() && (v.position.array() <= hi.array()).all())
      crop.push_back(v.position);
  r.crop_voxels = crop.size();
  if (crop.size() < o.points) {
    r.error = scan_dir + "/cloud.ply: " + std::to_string(crop.size()) +
              " voxels around the object, fewer than " + std::to_string(o.points) + " points";
    return r;
  }
  const std::vector<std::uint8_t> labels =
      truth_labels(crop, truth, o.truth_radius_m, &r.beyond_truth_radius);
  LabelledCloud scene;
  for (std::size_t i = 0; i < crop.size(); ++i) scene.push(crop[i].cast<float>(), labels[i]);
  if (!sample_cloud(scene, o.points, rng, &r.cloud))
    r.error = scan_dir + ": sampling failed";  // unreachable: the crop holds enough voxels
  return r;
}

namespace {
struct ObjectRow {
  std::uint32_t id = 0;
  std::uint8_t family = 0;
  Split split = Split::kTrain;
  std::string folder;
};

std::string read_objects_csv(const std::string& path, std::vector<ObjectRow>* rows) {
  std::ifstream f(path);
  if (!f) return path + ": cannot open (write it with echosight-seg-dataset --export-meshes)";
  std::string line;
  std::getline(f, line);
  if (line != "id,family,split,file") return path + ":1: not the objects.csv header";
  for (int n = 2; std::getline(f, line); ++n) {
    if (line.empty()) continue;
    std::stringstream ss(line);
    std::string id, family, split, file;
    std::getline(ss, id, ',');
    std::getline(ss, family, ',');
    std::getline(ss, split, ',');
    std::getline(ss, file);
    ObjectRow r;
    try {
      r.id = static_cast<std::uint32_t>(std::stoul(id));
      r.family = static_cast<std::uint8_t>(std::stoul(family));
    } catch (const std::exception&) {
      return path + ":" + std::to_string(n) + ": id and family must be numbers";
    }
    bool known = false;
    for (Split s : {Split::kTrain, Split::kVal, Split::kTest})
      if (split == split_name(s)) {
        r.split = s;
        known = true;
      }
    if (!known)
      return path + ":" + std::to_string(n) + ": split '" + split + "' is not train, val or test";
    if (file.size() < 5 || file.substr(file.size() - 4) != ".ply")
      return path + ":" + std::to_string(n) + ": file '" + file + "' is not a .ply";
    r.folder = file.substr(0, file.size() - 4);
    rows->push_back(r);
  }
  if (rows->empty()) return path + ": no objects";
  return "";
}
}  // namespace

ScanDatasetSummary generate_scan_dataset(
    const ScanDatasetOptions& o,
    const std::function<void(std::size_t, std::size_t, const std::string&)>& progress) {
  ScanDatasetSummary sum;
  std::vector<ObjectRow> rows;
  sum.error = read_objects_csv(o.scans_dir + "/objects.csv", &rows);
  if (!sum.error.empty()) return sum;
  std::error_code ec;
  std::filesystem::create_directories(o.out_dir, ec);
  if (ec) {
    sum.error = o.out_dir + ": cannot create (" + ec.message() + ")";
    return sum;
  }
  // Crop first (the split files' headers carry their sample counts).
  std::vector<DatasetSample> samples[3];
  std::vector<std::uint64_t> label_counts(kSegClassCount, 0);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const ObjectRow& row = rows[i];
    DatasetRng rng(o.seed * 0x9e3779b97f4a7c15ULL + row.id + 1);
    ScanCrop c = crop_scan(o.scans_dir + "/" + row.folder, o.crop, rng);
    std::string note;
    if (!c.error.empty()) {
      if (c.crop_voxels == 0 && c.cloud_voxels == 0) {
        sum.error = c.error;  // a missing or broken scan is an error, not a skip
        return sum;
      }
      ++sum.skipped;
      note = c.error;
    } else {
      DatasetSample s;
      s.object_id = row.id;
      s.family = row.family;
      s.variant = static_cast<std::uint8_t>(SceneVariant::kScan);
      std::copy(c.cloud.centre, c.cloud.centre + 3, s.centre);
      s.scale = c.cloud.scale;
      s.xyz = std::move(c.cloud.xyz);
      s.labels = std::move(c.cloud.labels);
      if (row.split == Split::kTrain)
        for (std::uint8_t l : s.labels) ++label_counts[l];
      samples[static_cast<int>(row.split)].push_back(std::move(s));
    }
    if (progress) progress(i + 1, rows.size(), note);
  }
  for (int s = 0; s < 3; ++s) {
    DatasetHeader h;
    h.class_count = kSegClassCount;
    h.points = static_cast<std::uint32_t>(o.crop.points);
    h.split = static_cast<Split>(s);
    h.seed = o.seed;
    h.sample_count = samples[s].size();
    sum.samples[s] = samples[s].size();
    DatasetWriter w;
    sum.error = w.open(o.out_dir + "/" + split_file_name(h.split), h);
    for (std::size_t k = 0; k < samples[s].size() && sum.error.empty(); ++k)
      sum.error = w.append(samples[s][k]);
    if (sum.error.empty()) sum.error = w.finish();
    if (!sum.error.empty()) return sum;
  }
  std::ofstream(o.out_dir + "/COMMAND.txt") << o.command_line << "\n";
  std::ofstream js(o.out_dir + "/dataset.json");
  js << "{\n  \"source\": \"scans\",\n  \"scans\": \"" << o.scans_dir
     << "\",\n  \"seed\": " << o.seed << ",\n  \"objects\": " << rows.size()
     << ",\n  \"skipped\": " << sum.skipped << ",\n  \"points\": " << o.crop.points
     << ",\n  \"samples\": {\"train\": " << sum.samples[0] << ", \"val\": " << sum.samples[1]
     << ", \"test\": " << sum.samples[2] << "},\n  \"train_label_counts\": {";
  for (int c = 0; c < kSegClassCount; ++c)
    js << (c ? ", " : "") << '"' << seg_class_name(c)
       << "\": " << label_counts[static_cast<std::size_t>(c)];
  js << "}\n}\n";
  return sum;
}

}  // namespace echosight::seg

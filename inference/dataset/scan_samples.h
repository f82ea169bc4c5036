#pragma once
// Training clouds from the scan path (issue #26 item 2): what the budgeted worker sees, not mesh
// centroids. Each dataset object was written as a mesh (DatasetOptions::mesh_dir), laid in the
// simulated tank and scanned by echosightd (scripts/scan-dataset); here each scan's voxels
// (cloud.ply: the echo filter, the back-projection, the voxel means and the evidence map's
// carving) are cropped to the object and its bed margin, labelled from the simulator's truth
// (truth_labels.h) and sampled as the generator samples its scenes (scene.h sample_cloud: FPS,
// then the network's normalisation). Variant SceneVariant::kScan; the object's split, family and
// id are those of its row in objects.csv, so a scan sample never crosses the split of its mesh.
//
// Layout of SCANS (docs/segmentation.md, "Training clouds from the scan path"): objects.csv (as
// the generator wrote it) and one folder per row, named as its file without ".ply", holding an
// echosightd --out folder.
#include <cstdint>
#include <functional>
#include <string>

#include "inference/dataset/dataset_rng.h"
#include "inference/dataset/scene.h"

namespace echosight::seg {

struct ScanCropOptions {
  std::size_t points = 1024;
  double truth_radius_m = 0.002;  // a voxel farther from every truth sample is 'none'
  double margin = 0.05;  // bed kept around the object, times its larger footprint side (>= 1 cm)
};

struct ScanCrop {
  SampledCloud cloud;
  std::size_t cloud_voxels = 0, crop_voxels = 0, beyond_truth_radius = 0;
  std::string error;  // empty on success; names the file or the shortfall
};

// One scan folder (cloud.ply, truth_surface.ply) as one sample.
ScanCrop crop_scan(const std::string& scan_dir, const ScanCropOptions& options, DatasetRng& rng);

struct ScanDatasetOptions {
  std::string scans_dir, out_dir;
  std::uint64_t seed = 1;  // the FPS draws
  ScanCropOptions crop;
  std::string command_line;  // written to out_dir/COMMAND.txt
};

struct ScanDatasetSummary {
  std::size_t samples[3] = {0, 0, 0};  // per Split
  std::size_t skipped = 0;             // scans with fewer voxels in the crop than points
  std::string error;
};

// Writes out_dir/{train,val,test}.esseg and dataset.json from the scans; progress(done, total).
ScanDatasetSummary generate_scan_dataset(
    const ScanDatasetOptions& options,
    const std::function<void(std::size_t, std::size_t, const std::string&)>& progress);

}  // namespace echosight::seg

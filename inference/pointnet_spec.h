#pragma once
// The PointNet segmentation architecture, shared by the libtorch trainer and the Eigen kernel
// (widths in inference/README.md). Per point: input T-Net (shared MLP tnet_conv, max-pool,
// fully connected tnet_fc, a 3x3 matrix) -> shared MLP mlp1 (the local feature) -> shared MLP
// mlp2 -> max-pool over points (the global feature) -> [local, global] concatenated -> shared
// MLP head -> per-point class logits. The local feature is mlp1's output, followed by the outputs
// of the first `skip` mlp2 layers (0 by default: the original's simple segmentation network; its
// part-segmentation network concatenates every layer's, the per-point context a head otherwise
// lacks at part boundaries). Every layer but the two output ones is linear + batch
// norm (eps 1e-5) + ReLU. No feature T-Net (see the README).
#include <optional>
#include <string>
#include <vector>

namespace echosight::seg {

struct DenseLayer {
  std::string name;  // tensor name prefix, e.g. "mlp2.1"
  int in = 0, out = 0;
  bool batch_norm_relu = true;
};

struct PointNetSpec {
  int classes = 8;
  std::vector<int> tnet_conv{64, 128, 1024};
  std::vector<int> tnet_fc{512, 256};
  std::vector<int> mlp1{64, 64};
  std::vector<int> mlp2{64, 128, 1024};
  std::vector<int> head{512, 256, 128};
  int skip = 0;  // mlp2 layers whose outputs join the local feature; less than mlp2.size()

  // The original PointNet segmentation widths (Qi et al. 2017; skip 0) and the preset trained on
  // the 2 CPU cores here (half the widths, a quarter of the multiply-adds; skip 2: mlp2's first
  // two outputs join the local feature, inference/README.md says why).
  static PointNetSpec paper(int classes);
  static PointNetSpec cpu(int classes);

  int local_width() const {
    int w = mlp1.back();
    for (int i = 0; i < skip; ++i) w += mlp2[static_cast<std::size_t>(i)];
    return w;
  }
  int global_width() const { return mlp2.back(); }
  // All layers in evaluation order: tnet.conv*, tnet.fc*, tnet.out, mlp1.*, mlp2.*, head.*,
  // head.out.
  std::vector<DenseLayer> layers() const;
  // "pointnet_seg_v1 classes=8 tnet_conv=64,128,1024 tnet_fc=512,256 mlp1=64,64 ..."; " skip=K"
  // is appended only when skip > 0, so the strings of files without it are unchanged.
  std::string architecture() const;
  // The spec of an architecture string, or nullopt and *error.
  static std::optional<PointNetSpec> parse(const std::string& architecture, std::string* error);
};

inline constexpr float kBatchNormEps = 1e-5f;

}  // namespace echosight::seg

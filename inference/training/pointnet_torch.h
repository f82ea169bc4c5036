#pragma once
// The PointNet segmentation network of pointnet_spec.h in libtorch, and its exchange with the
// weight file. Includes the torch headers: only the trainer, the evaluation tool and the parity
// tests include this (torch headers cost seconds per translation unit).
#include <torch/torch.h>

#include "inference/pointnet_spec.h"
#include "inference/weights_file.h"

namespace echosight::seg {

class PointNetSegImpl : public torch::nn::Module {
 public:
  explicit PointNetSegImpl(const PointNetSpec& spec);
  // x: (B, 3, N) normalised points -> logits (B, classes, N).
  torch::Tensor forward(torch::Tensor x);
  const PointNetSpec& spec() const { return spec_; }

  // The weights as a weight file (batch norm unfolded: the kernel folds them).
  WeightFile export_weights();
  // Loads a weight file of the same architecture; empty string on success.
  std::string import_weights(const WeightFile& w);

 private:
  struct Layer {
    DenseLayer desc;
    torch::nn::Conv1d conv{nullptr};  // shared per-point layers
    torch::nn::Linear fc{nullptr};    // T-Net fully connected layers
    torch::nn::BatchNorm1d bn{nullptr};
  };
  torch::Tensor apply(Layer& l, torch::Tensor t);
  torch::Tensor& weight_of(Layer& l);
  torch::Tensor& bias_of(Layer& l);
  PointNetSpec spec_;
  std::vector<Layer> layers_;
};
TORCH_MODULE(PointNetSeg);

}  // namespace echosight::seg

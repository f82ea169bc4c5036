#pragma once
// The multi-view completion generator and PatchGAN discriminator of completion/mvpcc_spec.h in
// libtorch, the generator losses, and the generator's exchange with the weight file (every
// parameter and buffer by name). Includes the torch headers: only the trainer and the torch
// tests include this.
#include <torch/torch.h>

#include "inference/completion/mvpcc_spec.h"
#include "inference/weights_file.h"

namespace echosight::completion {

class MvpccGeneratorImpl : public torch::nn::Module {
 public:
  explicit MvpccGeneratorImpl(const MvpccSpec& spec);
  // x: (B, views, 3, S, S) -> inpainted views, same shape, in [0, 1].
  torch::Tensor forward(torch::Tensor x);
  const MvpccSpec& spec() const { return spec_; }
  seg::WeightFile export_weights();
  std::string import_weights(const seg::WeightFile& w);  // empty on success

 private:
  MvpccSpec spec_;
  std::vector<torch::nn::Conv2d> enc_;
  std::vector<torch::nn::InstanceNorm2d> enc_norm_;
  torch::nn::Conv2d fuse_{nullptr};
  torch::nn::InstanceNorm2d fuse_norm_{nullptr};
  std::vector<torch::nn::ConvTranspose2d> dec_;
  std::vector<torch::nn::InstanceNorm2d> dec_norm_;
  torch::nn::Conv2d out_{nullptr};
};
TORCH_MODULE(MvpccGenerator);

class PatchDiscriminatorImpl : public torch::nn::Module {
 public:
  explicit PatchDiscriminatorImpl(const MvpccSpec& spec);
  // input, candidate: (N, 3, S, S) -> patch logits (N, 1, h, w); *features (if given) gets the
  // intermediate activations for feature matching.
  torch::Tensor forward(torch::Tensor input, torch::Tensor candidate,
                        std::vector<torch::Tensor>* features = nullptr);

 private:
  std::vector<torch::nn::Conv2d> conv_;
  std::vector<torch::nn::InstanceNorm2d> norm_;
  torch::nn::Conv2d out_{nullptr};
};
TORCH_MODULE(PatchDiscriminator);

// Mean squared difference of the Sobel gradient magnitudes of two (N, C, S, S) image batches,
// per channel (3 x 3 Sobel, replicate padding).
torch::Tensor sobel_magnitude_mse(const torch::Tensor& a, const torch::Tensor& b);
// MSE over the pixels where the truth is foreground (multi_view.h's threshold).
torch::Tensor object_mse(const torch::Tensor& pred, const torch::Tensor& truth);

}  // namespace echosight::completion

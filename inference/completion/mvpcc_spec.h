#pragma once
// The multi-view completion network's shape (MVPCC-Net style, seed paper Fig. 4): a shared
// encoder per view, a fusion of all views' bottleneck features, a shared decoder producing the
// inpainted views, and a PatchGAN discriminator on each view. No torch here: the trainer
// (inference/training/mvpcc_torch.h), the weight file's architecture string and the
// Eigen kernel share it.
//
// Generator, per view (views share every weight), input and output views x 3 x S x S in [0, 1]
// (multi_view.h's encoding):
//   encoder: `depth` blocks  conv 4x4 stride 2 pad 1 -> instance norm (not the first) -> leaky
//            ReLU 0.2, widths base * 2^i capped at base * 8 (S -> S / 2^depth);
//   fusion:  the views' bottlenecks concatenated (views * Cb channels) -> conv 1x1 -> Cb ->
//            instance norm -> ReLU, broadcast back and concatenated to each view's bottleneck;
//   decoder: `depth` blocks  transposed conv 4x4 stride 2 pad 1 -> instance norm -> ReLU, each
//            after the first fed [previous, encoder skip of the same scale] (U-Net), the last a
//            conv 3x3 to 3 channels + sigmoid.
// Discriminator (per view): [input view, candidate view] (6 channels) -> conv 4x4 s2 (base,
//   2 base, 4 base; instance norm after the first) -> leaky ReLU 0.2 -> conv 4x4 s1 -> 1
//   channel of patch logits.
#include <cstdint>
#include <string>

namespace echosight::completion {

struct MvpccSpec {
  int size = 128;  // views are size x size
  int base = 16;   // first encoder width
  int depth = 4;   // down-samplings
  int views = 4;

  // The paper's input size (4 x 256 x 256 x 3), pix2pix widths.
  static MvpccSpec paper() { return {256, 64, 5, 4}; }
  // The CPU size: 128 x 128, a quarter of the widths.
  static MvpccSpec cpu() { return {128, 16, 4, 4}; }
  int width(int level) const noexcept {  // encoder block `level` output channels
    const int w = base << level;
    return w < base * 8 ? w : base * 8;
  }
  std::string architecture() const;  // "mvpcc_v1 size=128 base=16 depth=4 views=4"
  // The spec of an architecture() string (every key once, any order), checked with check();
  // false and *error naming the key that is missing, unknown, repeated or bad.
  static bool parse(const std::string& architecture, MvpccSpec* out, std::string* error);
  // Empty when sane (size divisible by 2^depth, widths > 0), else what is wrong.
  std::string check() const;
};

// The generator loss weights: lambda1 MSE + lambda2 adversarial + lambda3 Sobel-magnitude MSE
// (+ object MSE on the truth's foreground pixels + discriminator feature matching).
// The pixel terms (MSE, Sobel, object) are squared errors of 8-bit pixel values, as the paper's
// views are 8-bit images: our [0, 1] views are scaled by pixel_scale (255) first. Why: on the
// [0, 1] scale an MSE of ~0.01 weighs ~1/500 of the adversarial term, the generator learns
// only to fool the discriminator and collapses to one image for every input (measured: the
// 2-epoch network of docs/completion.md scored F 0.046); on the 8-bit scale the pixel terms
// lead, as in pix2pix (L1 weight 100 against GAN 1). pixel_scale 1 gives the [0, 1] scale.
struct LossWeights {
  double mse = 0, adversarial = 0, sobel = 0, object = 0, feature_matching = 0;
  double pixel_scale = 255;
  double l1 = 0;  // mean absolute error of the 8-bit values
  // Mean absolute error of the depth along each view's forward axis, over the truth's
  // foreground pixels, in 8-bit units of the encoding (depth = 3 - p . direction, p = 2 c - 1).
  // Why: back-projection with on_ray reads only a pixel's depth, while the channel errors weigh
  // the two coordinates across the ray (which the pixel already fixes) twice as much as it.
  double depth = 0;
  // The paper's Methods: 5, 40, 500.
  static LossWeights methods() { return {5, 40, 500, 0, 0}; }
  // The paper's best configuration in Results: object 3, MSE 2, adversarial 10, feature
  // matching 10.
  static LossWeights results() { return {2, 10, 0, 3, 10}; }
  // Ours, the shipped one (docs/completion.md): L1 alone. Why: a squared error makes the
  // network write q * value where it gives a pixel odds q of being surface, so its foreground
  // (|value| > threshold) and its XYZ both depend on how sure it is, and the object term's
  // weight on the truth's few foreground pixels (about 5 %) makes it paint a blob around the
  // object; an absolute error's minimiser is the median - background below even odds, the
  // surface's own value above - which is what back-projection reads. No adversarial term:
  // within the training budget of 2 CPU cores it only slowed the steps.
  static LossWeights l1_only() {
    LossWeights w;
    w.l1 = 1;
    return w;
  }
};

}  // namespace echosight::completion

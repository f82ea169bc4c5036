#include "inference/training/mvpcc_torch.h"

#include <cstring>

#include "inference/completion/multi_view.h"

namespace echosight::completion {

namespace F = torch::nn::functional;

namespace {
torch::nn::InstanceNorm2d inorm(int c) {
  return torch::nn::InstanceNorm2d(torch::nn::InstanceNorm2dOptions(c).affine(true));
}
}  // namespace

MvpccGeneratorImpl::MvpccGeneratorImpl(const MvpccSpec& spec) : spec_(spec) {
  int in = 3;
  for (int i = 0; i < spec.depth; ++i) {
    const int out = spec.width(i);
    enc_.push_back(register_module(
        "enc" + std::to_string(i),
        torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, 4).stride(2).padding(1))));
    enc_norm_.push_back(register_module("enc" + std::to_string(i) + "_norm", inorm(out)));
    in = out;
  }
  const int cb = spec.width(spec.depth - 1);
  fuse_ =
      register_module("fuse", torch::nn::Conv2d(torch::nn::Conv2dOptions(spec.views * cb, cb, 1)));
  fuse_norm_ = register_module("fuse_norm", inorm(cb));
  // Decoder block j up-samples from level depth-1-j to depth-2-j; its input is the bottleneck
  // plus fusion (j = 0) or [previous output, encoder skip].
  int prev = 2 * cb;
  for (int j = 0; j < spec.depth; ++j) {
    const int level = spec.depth - 2 - j;  // output scale's encoder level (-1: full size)
    const int out = level >= 0 ? spec.width(level) : spec.base;
    dec_.push_back(
        register_module("dec" + std::to_string(j),
                        torch::nn::ConvTranspose2d(
                            torch::nn::ConvTranspose2dOptions(prev, out, 4).stride(2).padding(1))));
    dec_norm_.push_back(register_module("dec" + std::to_string(j) + "_norm", inorm(out)));
    prev = level >= 0 ? out + spec.width(level) : out;
  }
  out_ = register_module("out", torch::nn::Conv2d(torch::nn::Conv2dOptions(prev, 3, 3).padding(1)));
}

torch::Tensor MvpccGeneratorImpl::forward(torch::Tensor x) {
  const auto B = x.size(0), V = x.size(1), S = x.size(3);
  torch::Tensor h = x.reshape({B * V, 3, S, S});
  std::vector<torch::Tensor> skips;
  for (std::size_t i = 0; i < enc_.size(); ++i) {
    h = enc_[i]->forward(h);
    if (i > 0) h = enc_norm_[i]->forward(h);
    h = F::leaky_relu(h, F::LeakyReLUFuncOptions().negative_slope(0.2));
    skips.push_back(h);
  }
  const auto cb = h.size(1), hb = h.size(2), wb = h.size(3);
  // Fusion: every view's bottleneck seen by every view.
  torch::Tensor fused = h.reshape({B, V * cb, hb, wb});
  fused = torch::relu(fuse_norm_->forward(fuse_->forward(fused)));
  fused = fused.unsqueeze(1).expand({B, V, cb, hb, wb}).reshape({B * V, cb, hb, wb});
  h = torch::cat({h, fused}, 1);
  for (std::size_t j = 0; j < dec_.size(); ++j) {
    h = torch::relu(dec_norm_[j]->forward(dec_[j]->forward(h)));
    const int level = spec_.depth - 2 - static_cast<int>(j);
    if (level >= 0) h = torch::cat({h, skips[static_cast<std::size_t>(level)]}, 1);
  }
  return torch::sigmoid(out_->forward(h)).reshape({B, V, 3, S, S});
}

seg::WeightFile MvpccGeneratorImpl::export_weights() {
  seg::WeightFile f;
  f.architecture = spec_.architecture();
  auto add = [&](const std::string& name, const torch::Tensor& t) {
    seg::WeightTensor w;
    w.name = name;
    w.shape.assign(t.sizes().begin(), t.sizes().end());
    const torch::Tensor c = t.detach().to(torch::kFloat).contiguous();
    w.data.resize(static_cast<std::size_t>(c.numel()));
    std::memcpy(w.data.data(), c.data_ptr<float>(), w.data.size() * 4);
    f.tensors.push_back(std::move(w));
  };
  for (const auto& p : named_parameters()) add(p.key(), p.value());
  for (const auto& b : named_buffers()) add(b.key(), b.value());
  return f;
}

std::string MvpccGeneratorImpl::import_weights(const seg::WeightFile& w) {
  if (w.architecture != spec_.architecture())
    return "weight file architecture '" + w.architecture + "' is not this model's '" +
           spec_.architecture() + "'";
  torch::NoGradGuard ng;
  std::string error;
  auto copy = [&](const std::string& name, torch::Tensor t) {
    if (!error.empty()) return;
    std::vector<std::int64_t> shape(t.sizes().begin(), t.sizes().end());
    const seg::WeightTensor* src = seg::expect_tensor(w, name, shape, &error);
    if (!src) return;
    t.copy_(torch::from_blob(const_cast<float*>(src->data.data()), t.sizes(), torch::kFloat));
  };
  for (auto& p : named_parameters()) copy(p.key(), p.value());
  for (auto& b : named_buffers()) copy(b.key(), b.value());
  return error;
}

PatchDiscriminatorImpl::PatchDiscriminatorImpl(const MvpccSpec& spec) {
  int in = 6;
  for (int i = 0; i < 3; ++i) {
    const int out = spec.base << i;
    conv_.push_back(register_module(
        "conv" + std::to_string(i),
        torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, 4).stride(2).padding(1))));
    norm_.push_back(register_module("norm" + std::to_string(i), inorm(out)));
    in = out;
  }
  out_ = register_module("out", torch::nn::Conv2d(torch::nn::Conv2dOptions(in, 1, 4).padding(1)));
}

torch::Tensor PatchDiscriminatorImpl::forward(torch::Tensor input, torch::Tensor candidate,
                                              std::vector<torch::Tensor>* features) {
  torch::Tensor h = torch::cat({input, candidate}, 1);
  for (std::size_t i = 0; i < conv_.size(); ++i) {
    h = conv_[i]->forward(h);
    if (i > 0) h = norm_[i]->forward(h);
    h = F::leaky_relu(h, F::LeakyReLUFuncOptions().negative_slope(0.2));
    if (features) features->push_back(h);
  }
  return out_->forward(h);
}

torch::Tensor sobel_magnitude_mse(const torch::Tensor& a, const torch::Tensor& b) {
  const auto C = a.size(1);
  const torch::Tensor kx = torch::tensor({-1.0f, 0.0f, 1.0f, -2.0f, 0.0f, 2.0f, -1.0f, 0.0f, 1.0f})
                               .reshape({1, 1, 3, 3});
  const torch::Tensor wx = kx.repeat({C, 1, 1, 1}), wy = kx.transpose(2, 3).repeat({C, 1, 1, 1});
  auto magnitude = [&](const torch::Tensor& x) {
    const torch::Tensor p = F::pad(x, F::PadFuncOptions({1, 1, 1, 1}).mode(torch::kReplicate));
    const torch::Tensor gx = F::conv2d(p, wx, F::Conv2dFuncOptions().groups(C));
    const torch::Tensor gy = F::conv2d(p, wy, F::Conv2dFuncOptions().groups(C));
    return torch::sqrt(gx * gx + gy * gy + 1e-8);
  };
  return F::mse_loss(magnitude(a), magnitude(b));
}

torch::Tensor object_mse(const torch::Tensor& pred, const torch::Tensor& truth) {
  // Foreground: the truth's encoded value farther than the threshold from 0 (channel dim -3).
  const torch::Tensor mask =
      (truth.pow(2).sum(-3, true) > kForegroundThreshold * kForegroundThreshold).to(pred.dtype());
  const torch::Tensor err = (pred - truth).pow(2) * mask;
  return err.sum() / (mask.sum() * 3 + 1);
}

}  // namespace echosight::completion

#include "inference/training/pointnet_torch.h"

namespace echosight::seg {

PointNetSegImpl::PointNetSegImpl(const PointNetSpec& spec) : spec_(spec) {
  for (const DenseLayer& d : spec.layers()) {
    Layer l;
    l.desc = d;
    std::string reg = d.name;
    std::replace(reg.begin(), reg.end(), '.', '_');
    const bool fc = d.name.rfind("tnet.fc", 0) == 0 || d.name == "tnet.out";
    if (fc)
      l.fc = register_module(reg, torch::nn::Linear(d.in, d.out));
    else
      l.conv = register_module(reg, torch::nn::Conv1d(torch::nn::Conv1dOptions(d.in, d.out, 1)));
    if (d.batch_norm_relu)
      l.bn = register_module(
          reg + "_bn",
          torch::nn::BatchNorm1d(torch::nn::BatchNorm1dOptions(d.out).eps(kBatchNormEps)));
    layers_.push_back(std::move(l));
  }
  // The T-Net starts as the identity transform.
  for (Layer& l : layers_)
    if (l.desc.name == "tnet.out") {
      torch::NoGradGuard ng;
      l.fc->weight.zero_();
      l.fc->bias.zero_();
    }
}

torch::Tensor PointNetSegImpl::apply(Layer& l, torch::Tensor t) {
  t = l.conv ? l.conv->forward(t) : l.fc->forward(t);
  return l.bn ? torch::relu(l.bn->forward(t)) : t;
}

torch::Tensor& PointNetSegImpl::weight_of(Layer& l) {
  return l.conv ? l.conv->weight : l.fc->weight;
}
torch::Tensor& PointNetSegImpl::bias_of(Layer& l) { return l.conv ? l.conv->bias : l.fc->bias; }

torch::Tensor PointNetSegImpl::forward(torch::Tensor x) {
  const auto B = x.size(0), N = x.size(2);
  std::size_t i = 0;
  torch::Tensor h = x;
  for (; layers_[i].desc.name.rfind("tnet.conv", 0) == 0; ++i) h = apply(layers_[i], h);
  h = std::get<0>(h.max(2));
  for (; layers_[i].desc.name.rfind("tnet.fc", 0) == 0; ++i) h = apply(layers_[i], h);
  h = apply(layers_[i++], h);  // tnet.out
  const torch::Tensor t = h.view({B, 3, 3}) + torch::eye(3, x.options()).unsqueeze(0);
  h = torch::bmm(x.transpose(1, 2), t).transpose(1, 2);
  for (; layers_[i].desc.name.rfind("mlp1.", 0) == 0; ++i) h = apply(layers_[i], h);
  std::vector<torch::Tensor> parts{h};  // the local feature's pieces, then the global one
  for (int m = 0; layers_[i].desc.name.rfind("mlp2.", 0) == 0; ++i, ++m) {
    h = apply(layers_[i], h);
    if (m < spec_.skip) parts.push_back(h);
  }
  const torch::Tensor global = std::get<0>(h.max(2));
  parts.push_back(global.unsqueeze(2).expand({B, global.size(1), N}));
  h = torch::cat(parts, 1);
  for (; i < layers_.size(); ++i) h = apply(layers_[i], h);
  return h;
}

namespace {
WeightTensor to_weight(const std::string& name, const torch::Tensor& t,
                       std::vector<std::int64_t> shape) {
  WeightTensor w;
  w.name = name;
  w.shape = std::move(shape);
  const torch::Tensor c = t.detach().to(torch::kFloat32).contiguous();
  w.data.assign(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
  return w;
}
}  // namespace

WeightFile PointNetSegImpl::export_weights() {
  WeightFile f;
  f.architecture = spec_.architecture();
  for (Layer& l : layers_) {
    const std::string& n = l.desc.name;
    const std::int64_t o = l.desc.out, in = l.desc.in;
    f.tensors.push_back(to_weight(n + ".weight", weight_of(l), {o, in}));
    f.tensors.push_back(to_weight(n + ".bias", bias_of(l), {o}));
    if (l.bn) {
      f.tensors.push_back(to_weight(n + ".bn.weight", l.bn->weight, {o}));
      f.tensors.push_back(to_weight(n + ".bn.bias", l.bn->bias, {o}));
      f.tensors.push_back(to_weight(n + ".bn.running_mean", l.bn->running_mean, {o}));
      f.tensors.push_back(to_weight(n + ".bn.running_var", l.bn->running_var, {o}));
    }
  }
  return f;
}

std::string PointNetSegImpl::import_weights(const WeightFile& w) {
  if (w.architecture != spec_.architecture())
    return "weight file architecture '" + w.architecture + "' is not this model's '" +
           spec_.architecture() + "'";
  torch::NoGradGuard ng;
  std::string error;
  const auto copy = [&](const std::string& name, torch::Tensor& dst) {
    std::vector<std::int64_t> shape(dst.sizes().begin(), dst.sizes().end());
    if (shape.size() == 3) shape.pop_back();  // conv1d kernel size 1
    const WeightTensor* t = expect_tensor(w, name, shape, &error);
    if (!t) return false;
    dst.copy_(torch::from_blob(const_cast<float*>(t->data.data()), dst.sizes(), torch::kFloat32));
    return true;
  };
  for (Layer& l : layers_) {
    const std::string& n = l.desc.name;
    if (!copy(n + ".weight", weight_of(l)) || !copy(n + ".bias", bias_of(l))) return error;
    if (l.bn && (!copy(n + ".bn.weight", l.bn->weight) || !copy(n + ".bn.bias", l.bn->bias) ||
                 !copy(n + ".bn.running_mean", l.bn->running_mean) ||
                 !copy(n + ".bn.running_var", l.bn->running_var)))
      return error;
  }
  return {};
}

}  // namespace echosight::seg

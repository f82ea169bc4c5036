#pragma once
// Test weights whose logit for class 1 is relu(x) and for class 2 relu(-x) (class 0 otherwise):
// the label depends on where a point is, so carrying labels back and cutting out are visible.
#include "inference/pointnet_spec.h"
#include "inference/seg_classes.h"
#include "inference/weights_file.h"

namespace echosight::seg::test_support {

inline WeightFile positional_weights() {
  const PointNetSpec spec = PointNetSpec::cpu(kSegClassCount);
  WeightFile w;
  w.architecture = spec.architecture();
  for (const DenseLayer& d : spec.layers()) {
    std::vector<float> W(std::size_t(d.out * d.in), 0.0f), b(std::size_t(d.out), 0.0f);
    if (d.name == "mlp1.0")
      W[0] = 1, W[std::size_t(d.in)] = -1;  // channels 0, 1: relu(x), relu(-x)
    if (d.name == "mlp1.1") W[0] = 1, W[std::size_t(d.in) + 1] = 1;
    if (d.name == "head.0") W[0] = 1, W[std::size_t(d.in) + 1] = 1;  // from local channels 0, 1
    if (d.name == "head.1" || d.name == "head.2") W[0] = 1, W[std::size_t(d.in) + 1] = 1;
    if (d.name == "head.out")
      W[std::size_t(d.in)] = 1, W[std::size_t(2 * d.in) + 1] = 1;  // class 1: x>0, class 2: x<0
    w.tensors.push_back({d.name + ".weight", {d.out, d.in}, W});
    w.tensors.push_back({d.name + ".bias", {d.out}, b});
    if (d.batch_norm_relu)
      for (const char* s : {".bn.weight", ".bn.bias", ".bn.running_mean", ".bn.running_var"})
        w.tensors.push_back(
            {d.name + s,
             {d.out},
             std::vector<float>(std::size_t(d.out),
                                std::string(s).find("bias") != std::string::npos ||
                                        std::string(s).find("mean") != std::string::npos
                                    ? 0.0f
                                    : 1.0f - 1e-5f)});
  }
  return w;
}

}  // namespace echosight::seg::test_support

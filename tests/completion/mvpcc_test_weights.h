#pragma once
// Generator weight files for tests that need a network but not a trained one: every tensor the
// libtorch generator (training/mvpcc_torch.h) exports, by name and shape, filled with a
// deterministic pseudo-random sequence (weights ~ U(-a, a) with a = 1 / sqrt(fan-in), like
// torch's default init; norm scales near 1, shifts near 0). The output of such a network is
// arbitrary but fixed, which is what the worker, DDS and allocation tests need.
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "inference/completion/mvpcc_spec.h"
#include "inference/weights_file.h"

namespace echosight::completion::test_support {

inline seg::WeightFile mvpcc_test_weights(const MvpccSpec& spec, std::uint64_t seed = 1) {
  seg::WeightFile w;
  w.architecture = spec.architecture();
  std::uint64_t state = seed * 0x9E3779B97F4A7C15ull + 1;
  auto uniform = [&state] {  // splitmix64 -> [-1, 1)
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return static_cast<float>(static_cast<double>((z ^ (z >> 31)) >> 11) * 0x1.0p-52 - 1.0);
  };
  auto tensor = [&](const std::string& name, std::vector<std::int64_t> shape, float centre,
                    float spread) {
    std::size_t n = 1;
    for (auto d : shape) n *= static_cast<std::size_t>(d);
    std::vector<float> v(n);
    for (float& x : v) x = centre + spread * uniform();
    w.tensors.push_back({name, std::move(shape), std::move(v)});
  };
  auto conv = [&](const std::string& name, std::int64_t out, std::int64_t in, std::int64_t k,
                  bool transposed) {
    const float a = 1.0f / std::sqrt(static_cast<float>(in * k * k));
    if (transposed)
      tensor(name + ".weight", {in, out, k, k}, 0, a);
    else
      tensor(name + ".weight", {out, in, k, k}, 0, a);
    tensor(name + ".bias", {out}, 0, a);
  };
  auto norm = [&](const std::string& name, std::int64_t c) {
    tensor(name + ".weight", {c}, 1, 0.2f);
    tensor(name + ".bias", {c}, 0, 0.2f);
  };
  int in = 3;
  for (int i = 0; i < spec.depth; ++i) {
    const int out = spec.width(i);
    conv("enc" + std::to_string(i), out, in, 4, false);
    norm("enc" + std::to_string(i) + "_norm", out);
    in = out;
  }
  const int cb = spec.width(spec.depth - 1);
  conv("fuse", cb, spec.views * cb, 1, false);
  norm("fuse_norm", cb);
  int prev = 2 * cb;
  for (int j = 0; j < spec.depth; ++j) {
    const int level = spec.depth - 2 - j;
    const int out = level >= 0 ? spec.width(level) : spec.base;
    conv("dec" + std::to_string(j), out, prev, 4, true);
    norm("dec" + std::to_string(j) + "_norm", out);
    prev = level >= 0 ? out + spec.width(level) : out;
  }
  conv("out", 3, prev, 3, false);
  return w;
}

}  // namespace echosight::completion::test_support

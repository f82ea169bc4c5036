// The Eigen kernel against the libtorch model on the same weights: max |logit difference| <= 1e-4
// over 100 random clouds (issue #6), with batch-norm statistics and a T-Net far from identity so
// every fold is exercised.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "inference/kernel/pointnet_kernel.h"
#include "inference/seg_classes.h"
#include "inference/training/pointnet_torch.h"

using namespace echosight::seg;

namespace {
void randomise_statistics(PointNetSeg& m) {
  torch::NoGradGuard ng;
  for (auto& p : m->named_parameters()) {
    if (p.key().find("tnet_out") != std::string::npos) p.value().normal_(0, 0.05);
    if (p.key().find("_bn.weight") != std::string::npos) p.value().uniform_(0.5, 1.5);
    if (p.key().find("_bn.bias") != std::string::npos) p.value().uniform_(-0.2, 0.2);
  }
  for (auto& b : m->named_buffers()) {
    if (b.key().find("running_mean") != std::string::npos) b.value().uniform_(-0.2, 0.2);
    if (b.key().find("running_var") != std::string::npos) b.value().uniform_(0.5, 2.0);
  }
}

double max_logit_difference(const PointNetSpec& spec, int clouds) {
  torch::manual_seed(11);
  torch::set_num_threads(1);
  PointNetSeg model(spec);
  randomise_statistics(model);
  model->eval();
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("echosight_parity_" + std::to_string(::getpid()) + ".esw"))
                               .string();
  EXPECT_EQ(write_weight_file(path, model->export_weights()), "");
  const WeightLoad wl = read_weight_file(path);
  std::filesystem::remove(path);
  EXPECT_EQ(wl.error, "");
  std::string error;
  auto kernel = PointNetKernel::load(wl.file, &error);
  EXPECT_TRUE(kernel) << error;
  if (!kernel) return 1e9;
  std::vector<float> logits(PointNetKernel::kPoints * static_cast<std::size_t>(spec.classes));
  double worst = 0;
  torch::NoGradGuard ng;
  for (int c = 0; c < clouds; ++c) {
    torch::Tensor pts = torch::randn({PointNetKernel::kPoints, 3});
    pts = pts / pts.norm(2, 1).max();
    kernel->run(pts.data_ptr<float>(), logits.data());
    const torch::Tensor ref = model->forward(pts.t().unsqueeze(0)).squeeze(0).t().contiguous();
    const torch::Tensor ours =
        torch::from_blob(logits.data(), {PointNetKernel::kPoints, spec.classes}, torch::kFloat32);
    worst = std::max(worst, (ref - ours).abs().max().item<double>());
  }
  return worst;
}
}  // namespace

TEST(KernelParity, CpuPresetMatchesLibtorchOn100Clouds) {
  const double d = max_logit_difference(PointNetSpec::cpu(kSegClassCount), 100);
  std::printf("cpu preset: max |logit difference| %.3g over 100 clouds\n", d);
  EXPECT_LE(d, 1e-4);
}

TEST(KernelParity, PaperWidthsMatchLibtorch) {
  const double d = max_logit_difference(PointNetSpec::paper(kSegClassCount), 100);
  std::printf("paper widths: max |logit difference| %.3g over 100 clouds\n", d);
  EXPECT_LE(d, 1e-4);
}

TEST(KernelParity, CpuWidthsWithoutSkipLayersMatchLibtorch) {
  PointNetSpec spec = PointNetSpec::cpu(kSegClassCount);
  spec.skip = 0;  // the shipped preset before 2026-12-18
  const double d = max_logit_difference(spec, 100);
  std::printf("cpu widths, skip 0: max |logit difference| %.3g over 100 clouds\n", d);
  EXPECT_LE(d, 1e-4);
}

TEST(TorchWeights, ExportImportRoundTrip) {
  torch::manual_seed(2);
  PointNetSeg a(PointNetSpec::cpu(kSegClassCount)), b(PointNetSpec::cpu(kSegClassCount));
  randomise_statistics(a);
  ASSERT_EQ(b->import_weights(a->export_weights()), "");
  a->eval();
  b->eval();
  torch::NoGradGuard ng;
  const torch::Tensor x = torch::randn({2, 3, 1024});
  EXPECT_TRUE(torch::equal(a->forward(x), b->forward(x)));
  EXPECT_NE(PointNetSeg(PointNetSpec::paper(kSegClassCount))->import_weights(a->export_weights()),
            "");
}

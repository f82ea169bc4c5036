#include "inference/training/train_completion.h"

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "inference/completion/completion_eval.h"
#include "inference/completion/projection.h"
#include "inference/dataset/dataset_rng.h"
#include "inference/training/epoch_budget.h"
#include "inference/training/mvpcc_torch.h"

namespace echosight::completion {

namespace {

// (B, views, 3, S, S) tensors of samples idx[first..first+n): input views and truth views.
std::pair<torch::Tensor, torch::Tensor> make_batch(const std::vector<CompletionSample>& samples,
                                                   const std::vector<std::size_t>& idx,
                                                   std::size_t first, std::size_t n,
                                                   const ViewRig& rig) {
  const std::int64_t S = rig.height(), V = ViewRig::kViews, B = static_cast<std::int64_t>(n);
  torch::Tensor x = torch::empty({B, V, 3, S, S}), y = torch::empty({B, V, 3, S, S});
  for (std::size_t b = 0; b < n; ++b) {
    const CompletionSample& s = samples[idx[first + b]];
    const MultiView in = project_points(rig, input_points(s));
    // MultiView is [view][row][col][channel]; the network wants [view][channel][row][col].
    auto from = [&](const MultiView& mv) {
      return torch::from_blob(const_cast<float*>(mv.data.data()), {V, S, S, 3}, torch::kFloat)
          .permute({0, 3, 1, 2});
    };
    x[static_cast<std::int64_t>(b)].copy_(from(in));
    y[static_cast<std::int64_t>(b)].copy_(from(s.truth));
  }
  return {x, y};
}

void progress_bar(int epoch, int epochs, std::size_t done, std::size_t total, double g,
                  double mse) {
  const int w = 30, filled = static_cast<int>(w * done / std::max<std::size_t>(total, 1));
  std::fprintf(stderr, "\repoch %d/%d [%.*s%*s] %zu/%zu  G %.4f  MSE %.5f", epoch, epochs, filled,
               "##############################", w - filled, "", done, total, g, mse);
}

}  // namespace

CompletionTrainResult train_completion(const std::vector<CompletionSample>& train,
                                       const std::vector<CompletionSample>& val,
                                       const CompletionTrainOptions& opt) {
  CompletionTrainResult res;
  if (const std::string e = opt.spec.check(); !e.empty()) {
    res.error = "spec: " + e;
    return res;
  }
  if (train.empty()) {
    res.error = "no training samples";
    return res;
  }
  for (const auto* set : {&train, &val})
    for (const auto& s : *set)
      if (s.truth.height != opt.spec.size || s.truth.width != opt.spec.size) {
        res.error = "dataset views are " + std::to_string(s.truth.height) + "x" +
                    std::to_string(s.truth.width) + ", the network's " +
                    std::to_string(opt.spec.size);
        return res;
      }
  torch::manual_seed(opt.seed);
  at::set_num_threads(opt.threads);
  const ViewRig rig(opt.spec.size, opt.spec.size);
  MvpccGenerator gen(opt.spec);
  if (!opt.init_weights.empty()) {
    res.error = training::init_from_weight_file(opt.init_weights, *gen);
    if (!res.error.empty()) return res;
  }
  PatchDiscriminator disc(opt.spec);
  torch::optim::Adam g_opt(gen->parameters(),
                           torch::optim::AdamOptions(opt.learning_rate).betas({0.5, 0.999}));
  torch::optim::Adam d_opt(disc->parameters(),
                           torch::optim::AdamOptions(opt.learning_rate).betas({0.5, 0.999}));
  if (!opt.out_dir.empty()) std::filesystem::create_directories(opt.out_dir);
  std::ofstream log;
  if (!opt.out_dir.empty()) {
    log.open(opt.out_dir + "/train_log.csv");
    log << "epoch,g_loss,d_loss,train_mse,val_mse,seconds\n";
  }
  seg::DatasetRng shuffle_rng(opt.seed);
  std::vector<std::size_t> order(train.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  const LossWeights& L = opt.loss;
  const auto V = static_cast<std::int64_t>(ViewRig::kViews),
             S = static_cast<std::int64_t>(opt.spec.size);
  // Each view's forward axis, broadcast over (B, views, 3, S, S), for the depth term.
  torch::Tensor forward = torch::empty({1, V, 3, 1, 1});
  for (int v = 0; v < ViewRig::kViews; ++v)
    for (int a = 0; a < 3; ++a) forward[0][v][a] = rig.camera(v).forward[a];
  double best_val = 1e30;
  std::size_t steps = 0;
  training::EpochBudget budget(opt.time_limit_s);
  for (int epoch = 1; epoch <= opt.epochs; ++epoch) {
    if (!budget.may_start(epoch, opt.progress)) {
      res.stopped_by_time_limit = true;
      break;
    }
    for (std::size_t i = order.size(); i > 1; --i)
      std::swap(order[i - 1],
                order[static_cast<std::size_t>(shuffle_rng.unit() * static_cast<double>(i))]);
    CompletionEpochStats st;
    st.epoch = epoch;
    std::size_t batches = 0;
    gen->train();
    disc->train();
    for (std::size_t first = 0; first < order.size();
         first += static_cast<std::size_t>(opt.batch)) {
      const std::size_t n =
          std::min<std::size_t>(static_cast<std::size_t>(opt.batch), order.size() - first);
      auto [x, y] = make_batch(train, order, first, n, rig);
      const std::int64_t N = static_cast<std::int64_t>(n) * V;
      const torch::Tensor xv = x.reshape({N, 3, S, S}), yv = y.reshape({N, 3, S, S});
      torch::Tensor fake = gen->forward(x);
      const torch::Tensor fv = fake.reshape({N, 3, S, S});
      torch::Tensor d_loss = torch::zeros({});
      if (L.adversarial > 0 || L.feature_matching > 0) {
        d_opt.zero_grad();
        const torch::Tensor real_logits = disc->forward(xv, yv);
        const torch::Tensor fake_logits = disc->forward(xv, fv.detach());
        d_loss =
            0.5 *
            (torch::binary_cross_entropy_with_logits(real_logits, torch::ones_like(real_logits)) +
             torch::binary_cross_entropy_with_logits(fake_logits, torch::zeros_like(fake_logits)));
        d_loss.backward();
        d_opt.step();
      }
      g_opt.zero_grad();
      const torch::Tensor mse = torch::mse_loss(fake, y);
      const double px2 = L.pixel_scale * L.pixel_scale;  // squared errors of 8-bit values
      torch::Tensor g_loss = L.mse * px2 * mse;
      if (L.sobel > 0) g_loss = g_loss + L.sobel * px2 * sobel_magnitude_mse(fv, yv);
      if (L.object > 0) g_loss = g_loss + L.object * px2 * object_mse(fake, y);
      if (L.l1 > 0) g_loss = g_loss + L.l1 * L.pixel_scale * torch::l1_loss(fake, y);
      if (L.depth > 0) {
        // Encoded c = 0.5 + 0.5 p, so a depth difference along forward is 2 (c - c') . forward.
        const torch::Tensor fg = (y.abs().amax(2, /*keepdim=*/true) > 0.18).to(torch::kFloat);
        const torch::Tensor err = 2.0 * ((fake - y) * forward).sum(2, /*keepdim=*/true).abs();
        g_loss = g_loss + L.depth * L.pixel_scale * (err * fg).sum() / fg.sum().clamp_min(1.0);
      }
      if (L.adversarial > 0 || L.feature_matching > 0) {
        std::vector<torch::Tensor> f_fake, f_real;
        const torch::Tensor logits = disc->forward(xv, fv, &f_fake);
        if (L.adversarial > 0)
          g_loss = g_loss + L.adversarial * torch::binary_cross_entropy_with_logits(
                                                logits, torch::ones_like(logits));
        if (L.feature_matching > 0) {
          torch::NoGradGuard ng;
          disc->forward(xv, yv, &f_real);
        }
        if (L.feature_matching > 0) {
          torch::Tensor fm = torch::zeros({});
          for (std::size_t k = 0; k < f_fake.size(); ++k)
            fm = fm + torch::l1_loss(f_fake[k], f_real[k].detach());
          g_loss = g_loss + L.feature_matching * fm / static_cast<double>(f_fake.size());
        }
      }
      g_loss.backward();
      g_opt.step();
      const double m = mse.item<double>();
      res.step_mse.push_back(m);
      st.g_loss += g_loss.item<double>();
      st.d_loss += d_loss.item<double>();
      st.train_mse += m;
      ++batches;
      ++steps;
      if (opt.progress)
        progress_bar(epoch, opt.epochs, first + n, order.size(), g_loss.item<double>(), m);
      if (opt.max_steps && steps >= opt.max_steps) break;
    }
    st.g_loss /= static_cast<double>(batches);
    st.d_loss /= static_cast<double>(batches);
    st.train_mse /= static_cast<double>(batches);
    if (!val.empty()) {
      torch::NoGradGuard ng;
      gen->eval();
      std::vector<std::size_t> vi(val.size());
      for (std::size_t i = 0; i < vi.size(); ++i) vi[i] = i;
      double sum = 0;
      for (std::size_t first = 0; first < vi.size(); first += static_cast<std::size_t>(opt.batch)) {
        const std::size_t n =
            std::min<std::size_t>(static_cast<std::size_t>(opt.batch), vi.size() - first);
        auto [x, y] = make_batch(val, vi, first, n, rig);
        sum += torch::mse_loss(gen->forward(x), y).item<double>() * static_cast<double>(n);
      }
      st.val_mse = sum / static_cast<double>(vi.size());
    }
    st.seconds = budget.epoch_done();
    res.epochs.push_back(st);
    if (opt.progress)
      std::fprintf(stderr, "\repoch %d/%d  G %.4f  D %.4f  MSE %.5f  val MSE %.5f  %.1f s\n", epoch,
                   opt.epochs, st.g_loss, st.d_loss, st.train_mse, st.val_mse, st.seconds);
    if (!opt.out_dir.empty()) {
      log << st.epoch << "," << st.g_loss << "," << st.d_loss << "," << st.train_mse << ","
          << st.val_mse << "," << st.seconds << "\n"
          << std::flush;
      const seg::WeightFile w = gen->export_weights();
      std::string e = seg::write_weight_file(opt.out_dir + "/last.esw", w);
      const double score = val.empty() ? st.train_mse : st.val_mse;
      if (e.empty() && score < best_val) {
        best_val = score;
        res.best_weights = opt.out_dir + "/best.esw";
        e = seg::write_weight_file(res.best_weights, w);
      }
      if (!e.empty()) {
        res.error = e;
        return res;
      }
    }
    if (opt.max_steps && steps >= opt.max_steps) break;
  }
  return res;
}

}  // namespace echosight::completion

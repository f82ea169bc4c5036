#include "inference/training/train_seg.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "inference/dataset/dataset_rng.h"
#include "inference/training/epoch_budget.h"
#include "inference/training/pointnet_torch.h"

namespace echosight::seg {

std::vector<double> class_weights(const std::vector<DatasetSample>& samples, int classes,
                                  bool balanced) {
  std::vector<double> w(static_cast<std::size_t>(classes), 1.0);
  if (!balanced) return w;
  std::vector<double> count(static_cast<std::size_t>(classes), 0.0);
  double total = 0;
  for (const auto& s : samples)
    for (std::uint8_t l : s.labels) count[l] += 1, total += 1;
  for (std::size_t c = 0; c < w.size(); ++c)
    w[c] = count[c] > 0 ? total / (static_cast<double>(classes) * count[c]) : 0.0;
  return w;
}

namespace {
// A batch of samples[idx[first..first+n)] as (B, 3, N) points and (B, N) labels.
std::pair<torch::Tensor, torch::Tensor> make_batch(const std::vector<DatasetSample>& samples,
                                                   const std::vector<std::size_t>& idx,
                                                   std::size_t first, std::size_t n) {
  const auto P = static_cast<std::int64_t>(samples[idx[first]].labels.size());
  torch::Tensor x = torch::empty({static_cast<std::int64_t>(n), P, 3});
  torch::Tensor y = torch::empty({static_cast<std::int64_t>(n), P}, torch::kLong);
  for (std::size_t b = 0; b < n; ++b) {
    const DatasetSample& s = samples[idx[first + b]];
    std::memcpy(x[static_cast<std::int64_t>(b)].data_ptr<float>(), s.xyz.data(), 4 * s.xyz.size());
    auto ya = y.accessor<std::int64_t, 2>();
    for (std::int64_t p = 0; p < P; ++p)
      ya[static_cast<std::int64_t>(b)][p] = s.labels[static_cast<std::size_t>(p)];
  }
  return {x.transpose(1, 2).contiguous(), y};
}

// make_batch with TrainOptions::augment: each sample drawn by augment_seg_sample, with
// train_points points (0: the cloud's), its gaps and echoes counted in `r`.
std::pair<torch::Tensor, torch::Tensor> augmented_batch(const std::vector<DatasetSample>& samples,
                                                        const std::vector<std::size_t>& idx,
                                                        std::size_t first, std::size_t n,
                                                        const TrainOptions& opt, DatasetRng& rng,
                                                        TrainResult& r) {
  const std::size_t cloud = samples[idx[first]].labels.size();
  const std::size_t P =
      opt.train_points > 0 ? std::min<std::size_t>(opt.train_points, cloud) : cloud;
  const auto Pi = static_cast<std::int64_t>(P);
  torch::Tensor x = torch::empty({static_cast<std::int64_t>(n), Pi, 3});
  torch::Tensor y = torch::empty({static_cast<std::int64_t>(n), Pi}, torch::kLong);
  std::vector<std::uint8_t> labels(P);
  for (std::size_t b = 0; b < n; ++b) {
    const auto bi = static_cast<std::int64_t>(b);
    const SegAugmentCounts c = augment_seg_sample(samples[idx[first + b]], P, opt.augment, rng,
                                                  x[bi].data_ptr<float>(), labels.data());
    r.augmented_samples += 1;
    r.gap_samples += c.gap_dropped > 0 ? 1 : 0;
    r.floating_echoes += c.outliers;
    auto ya = y.accessor<std::int64_t, 2>();
    for (std::int64_t p = 0; p < Pi; ++p) ya[bi][p] = labels[static_cast<std::size_t>(p)];
  }
  return {x.transpose(1, 2).contiguous(), y};
}

struct EvalStats {
  double loss = 0;
  ConfusionMatrix cm{8};
};

std::vector<std::size_t> in_order(std::size_t n) {
  std::vector<std::size_t> idx(n);
  for (std::size_t i = 0; i < n; ++i) idx[i] = i;
  return idx;
}

// Samples a pass in training mode can take: batch norm in training mode needs two samples, so a
// lone last sample is left out.
std::size_t usable_samples(std::size_t n, std::size_t batch) {
  return n >= 2 && n % batch == 1 ? n - 1 : n;
}

// The model in evaluation mode, no grad, over samples in order, batch by batch:
// fn(logits (B, classes, N), labels (B, N)).
template <typename F>
void forward_in_order(PointNetSeg& model, const std::vector<DatasetSample>& samples, int batch,
                      F&& fn) {
  model->eval();
  torch::NoGradGuard ng;
  const std::vector<std::size_t> idx = in_order(samples.size());
  const auto B = static_cast<std::size_t>(batch);
  for (std::size_t first = 0; first < idx.size(); first += B) {
    auto [x, y] = make_batch(samples, idx, first, std::min(B, idx.size() - first));
    fn(model->forward(x), y);
  }
}

EvalStats evaluate(PointNetSeg& model, const std::vector<DatasetSample>& samples,
                   const torch::Tensor& weights, int classes, int batch) {
  EvalStats e{0, ConfusionMatrix(classes)};
  if (samples.empty()) return e;
  double loss_sum = 0;
  forward_in_order(model, samples, batch, [&](const torch::Tensor& logits, const torch::Tensor& y) {
    loss_sum += torch::nn::functional::cross_entropy(
                    logits, y, torch::nn::functional::CrossEntropyFuncOptions().weight(weights))
                    .item<double>() *
                static_cast<double>(y.size(0));
    const torch::Tensor pred = logits.argmax(1);
    auto pa = pred.accessor<std::int64_t, 2>();
    auto ya = y.accessor<std::int64_t, 2>();
    for (std::int64_t b = 0; b < pred.size(0); ++b)
      for (std::int64_t p = 0; p < pred.size(1); ++p)
        e.cm.add(static_cast<int>(ya[b][p]), static_cast<int>(pa[b][p]));
  });
  e.loss = loss_sum / static_cast<double>(samples.size());
  return e;
}

// Running statistics of every batch norm as the plain average over whole, unaugmented training
// clouds (momentum none: cumulative), with the weights untouched.
void recalibrate(PointNetSeg& model, const std::vector<DatasetSample>& samples, int batch) {
  std::vector<torch::nn::BatchNorm1dImpl*> norms;
  for (const auto& m : model->modules(/*include_self=*/false))
    if (auto* bn = m->as<torch::nn::BatchNorm1d>()) norms.push_back(bn);
  for (auto* bn : norms) {
    bn->reset_running_stats();
    bn->options.momentum(c10::nullopt);
  }
  model->train();
  torch::NoGradGuard ng;
  const std::vector<std::size_t> idx = in_order(samples.size());
  const auto B = static_cast<std::size_t>(batch);
  const std::size_t usable = usable_samples(idx.size(), B);
  for (std::size_t first = 0; first < usable; first += B) {
    auto [x, y] = make_batch(samples, idx, first, std::min(B, usable - first));
    model->forward(x);
  }
  for (auto* bn : norms) bn->options.momentum(0.1);
  model->eval();
}

// The alpha of TrainOptions::adjust_logits for `model` on `val`: the validation logits once, then
// every alpha's predictions.
double choose_logit_alpha(PointNetSeg& model, const std::vector<DatasetSample>& val,
                          const torch::Tensor& log_prior, int classes, int batch) {
  if (val.empty()) return 0;
  std::vector<torch::Tensor> logits, labels;
  forward_in_order(model, val, batch, [&](const torch::Tensor& l, const torch::Tensor& y) {
    logits.push_back(l);
    labels.push_back(y);
  });
  torch::NoGradGuard ng;
  const torch::Tensor l = torch::cat(logits), y = torch::cat(labels).flatten();
  double best_alpha = 0, best_score = -1;
  for (int step = 0; step <= 20; ++step) {
    const double alpha = 0.05 * step;
    const torch::Tensor pred = (l + alpha * log_prior.view({1, -1, 1})).argmax(1).flatten();
    ConfusionMatrix cm(classes);
    const auto* pp = pred.data_ptr<std::int64_t>();
    const auto* yp = y.data_ptr<std::int64_t>();
    for (std::int64_t i = 0; i < y.numel(); ++i)
      cm.add(static_cast<int>(yp[i]), static_cast<int>(pp[i]));
    const double score = std::min(cm.class_mean(), cm.overall());
    if (score > best_score) best_score = score, best_alpha = alpha;
  }
  return best_alpha;
}

void progress_bar(int epoch, int epochs, std::size_t done, std::size_t total, double loss,
                  double acc) {
  const int w = 30, filled = static_cast<int>(w * done / std::max<std::size_t>(total, 1));
  std::fprintf(stderr, "\repoch %d/%d [%.*s%*s] %zu/%zu loss %.4f acc %.3f", epoch, epochs, filled,
               "##############################", w - filled, "", done, total, loss, acc);
}
}  // namespace

TrainResult train_segmentation(const std::vector<DatasetSample>& train,
                               const std::vector<DatasetSample>& val, const TrainOptions& opt) {
  TrainResult r;
  if (train.empty()) {
    r.error = "no training samples";
    return r;
  }
  torch::manual_seed(opt.seed);
  at::set_num_threads(opt.threads);
  const int C = opt.spec.classes;
  r.class_weights = class_weights(train, C, opt.balanced);
  const torch::Tensor weights =
      torch::tensor(std::vector<float>(r.class_weights.begin(), r.class_weights.end()));
  PointNetSeg model(opt.spec);
  if (!opt.init_weights.empty()) {
    r.error = training::init_from_weight_file(opt.init_weights, *model);
    if (!r.error.empty()) return r;
  }
  torch::optim::Adam adam(model->parameters(), torch::optim::AdamOptions(opt.learning_rate));
  DatasetRng shuffle_rng(opt.seed ^ 0x5eedULL);
  DatasetRng augment_rng(opt.seed ^ 0xa09e47ULL);
  std::vector<std::size_t> idx = in_order(train.size());
  std::ofstream log;
  if (!opt.out_dir.empty()) {
    std::filesystem::create_directories(opt.out_dir);
    log.open(opt.out_dir + "/train_log.csv");
    log << "epoch,lr,train_loss,train_acc,val_loss,val_acc,val_class_mean,val_miou,seconds\n";
  }
  double best = -1;
  const auto B = static_cast<std::size_t>(opt.batch);
  // --recalibrate-bn's passes over the whole training clouds take about one epoch (36 s after
  // 35 s epochs, 2026-12-18): kept back, so that the whole run stays within the budget.
  training::EpochBudget budget(opt.time_limit_s, opt.recalibrate_batch_norm ? 1 : 0);
  for (int epoch = 1; epoch <= opt.epochs; ++epoch) {
    if (!budget.may_start(epoch, opt.progress)) {
      r.stopped_by_time_limit = true;
      break;
    }
    const double lr = opt.learning_rate * std::pow(0.5, (epoch - 1) / opt.lr_halve_every);
    for (auto& g : adam.param_groups()) static_cast<torch::optim::AdamOptions&>(g.options()).lr(lr);
    for (std::size_t i = idx.size(); i > 1; --i)
      std::swap(idx[i - 1],
                idx[static_cast<std::size_t>(shuffle_rng.unit() * static_cast<double>(i))]);
    model->train();
    double loss_sum = 0, correct = 0, seen = 0;
    const std::size_t usable = usable_samples(idx.size(), B);
    for (std::size_t first = 0; first < usable; first += B) {
      const std::size_t n = std::min(B, usable - first);
      auto [x, y] = opt.augment.active()
                        ? augmented_batch(train, idx, first, n, opt, augment_rng, r)
                        : make_batch(train, idx, first, n);
      if (!opt.augment.active() && opt.train_points > 0 && opt.train_points < x.size(2)) {
        std::vector<torch::Tensor> xs, ys;
        for (std::int64_t b = 0; b < x.size(0); ++b) {
          const torch::Tensor keep = torch::randperm(x.size(2)).narrow(0, 0, opt.train_points);
          xs.push_back(x[b].index_select(1, keep));
          ys.push_back(y[b].index_select(0, keep));
        }
        x = torch::stack(xs);
        y = torch::stack(ys);
      }
      // On-the-fly augmentation: a turn about z and Gaussian jitter.
      if (opt.rotate) {
        const torch::Tensor a = torch::rand({static_cast<std::int64_t>(n)}) * 6.2831853;
        const torch::Tensor c = torch::cos(a), s = torch::sin(a);
        const torch::Tensor xr =
            c.view({-1, 1}) * x.select(1, 0) - s.view({-1, 1}) * x.select(1, 1);
        const torch::Tensor yr =
            s.view({-1, 1}) * x.select(1, 0) + c.view({-1, 1}) * x.select(1, 1);
        x = torch::stack({xr, yr, x.select(1, 2)}, 1);
      }
      if (opt.jitter > 0) x = x + opt.jitter * torch::randn_like(x);
      adam.zero_grad();
      const torch::Tensor logits = model->forward(x);
      const torch::Tensor loss = torch::nn::functional::cross_entropy(
          logits, y, torch::nn::functional::CrossEntropyFuncOptions().weight(weights));
      loss.backward();
      adam.step();
      loss_sum += loss.item<double>() * static_cast<double>(n);
      correct += logits.argmax(1).eq(y).sum().item<double>();
      seen += static_cast<double>(y.numel());
      if (opt.progress)
        progress_bar(epoch, opt.epochs, first + n, usable,
                     loss_sum / static_cast<double>(first + n), correct / seen);
    }
    EpochStats st;
    st.epoch = epoch;
    st.learning_rate = lr;
    st.train_loss = loss_sum / static_cast<double>(usable);
    st.train_accuracy = correct / seen;
    const EvalStats ev = evaluate(model, val, weights, C, opt.batch);
    st.val_loss = ev.loss;
    st.val_accuracy = ev.cm.overall();
    st.val_class_mean = ev.cm.class_mean();
    st.val_miou = ev.cm.mean_iou();
    st.seconds = budget.epoch_done();
    r.epochs.push_back(st);
    if (opt.progress)
      std::fprintf(stderr,
                   "\repoch %d/%d lr %.2g train loss %.4f acc %.3f | val loss %.4f acc %.3f class "
                   "mean %.3f mIoU %.3f | %.1f s\n",
                   epoch, opt.epochs, lr, st.train_loss, st.train_accuracy, st.val_loss,
                   st.val_accuracy, st.val_class_mean, st.val_miou, st.seconds);
    if (!opt.out_dir.empty()) {
      log << epoch << ',' << lr << ',' << st.train_loss << ',' << st.train_accuracy << ','
          << st.val_loss << ',' << st.val_accuracy << ',' << st.val_class_mean << ',' << st.val_miou
          << ',' << st.seconds << "\n"
          << std::flush;
      model->eval();
      const WeightFile wf = model->export_weights();
      r.error = write_weight_file(opt.out_dir + "/last.esw", wf);
      if (r.error.empty() && st.val_class_mean > best) {
        best = st.val_class_mean;
        r.best_weights = opt.out_dir + "/best.esw";
        r.error = write_weight_file(r.best_weights, wf);
      }
      if (!r.error.empty()) return r;
    }
  }
  if (opt.recalibrate_batch_norm) {
    if (!r.best_weights.empty()) {
      r.error = training::init_from_weight_file(r.best_weights, *model);
      if (!r.error.empty()) return r;
    }
    recalibrate(model, train, opt.batch);
    if (opt.adjust_logits) {
      // log prior_c = -log(C w_c) from the balanced weights; absent classes keep their bias.
      const std::vector<double> bw = class_weights(train, C, true);
      std::vector<float> lp(static_cast<std::size_t>(C), 0.0f);
      for (std::size_t c = 0; c < lp.size(); ++c)
        if (bw[c] > 0) lp[c] = static_cast<float>(-std::log(C * bw[c]));
      const torch::Tensor log_prior = torch::tensor(lp);
      r.logit_alpha = choose_logit_alpha(model, val, log_prior, C, opt.batch);
      torch::NoGradGuard ng;
      bool found = false;
      for (auto& p : model->named_parameters())
        if (p.key() == "head_out.bias") p.value().add_(r.logit_alpha * log_prior), found = true;
      if (!found) {
        r.error = "adjust_logits: the model has no head_out.bias";
        return r;
      }
    }
    const EvalStats ev = evaluate(model, val, weights, C, opt.batch);
    r.recalibrated = true;
    EpochStats& st = r.recalibrated_stats;
    st.val_loss = ev.loss;
    st.val_accuracy = ev.cm.overall();
    st.val_class_mean = ev.cm.class_mean();
    st.val_miou = ev.cm.mean_iou();
    if (opt.progress)
      std::fprintf(stderr,
                   "batch norm recalibrated on %zu whole training clouds%s | val loss %.4f acc "
                   "%.3f class mean %.3f mIoU %.3f\n",
                   train.size(),
                   opt.adjust_logits
                       ? (", logits adjusted, alpha " + std::to_string(r.logit_alpha)).c_str()
                       : "",
                   st.val_loss, st.val_accuracy, st.val_class_mean, st.val_miou);
    if (!opt.out_dir.empty()) {
      r.recalibrated_weights = opt.out_dir + "/recalibrated.esw";
      r.error = write_weight_file(r.recalibrated_weights, model->export_weights());
    }
  }
  return r;
}

}  // namespace echosight::seg

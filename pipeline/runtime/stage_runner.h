#pragma once
// StageRunner: owns the thread of one Stage: applies its ThreadSpec, loops step() / sleep,
// raises the steady-state allocation probe after warm-up, and calls finish().
#include <thread>

#include "pipeline/runtime/stage.h"
#include "pipeline/runtime/thread_spec.h"

namespace echosight {

class StageRunner {
 public:
  static constexpr int kWarmupSteps = 16;  // steps before a stage counts as steady

  StageRunner(Stage* stage, ThreadSpec spec) : stage_(stage), spec_(std::move(spec)) {}
  ~StageRunner() { join(); }

  void start();
  void join();
  const ThreadApplyResult& applied() const { return applied_; }  // valid after started()
  bool started() const { return started_.load(std::memory_order_acquire); }
  Stage* stage() const { return stage_; }
  const ThreadSpec& spec() const { return spec_; }

 private:
  void run() noexcept;
  Stage* stage_;
  ThreadSpec spec_;
  ThreadApplyResult applied_;
  std::atomic<bool> started_{false};
  std::thread thread_;
};

}  // namespace echosight

#include "pipeline/runtime/stage_runner.h"

#include <chrono>

#include "pipeline/runtime/alloc_probe.h"

namespace echosight {

namespace alloc_probe {
thread_local bool tls_steady_stage = false;
}

void StageRunner::start() {
  thread_ = std::thread([this] { run(); });
}

void StageRunner::join() {
  if (thread_.joinable()) thread_.join();
}

void StageRunner::run() noexcept {
  applied_ = apply_to_current_thread(spec_);
  started_.store(true, std::memory_order_release);
  int worked = 0;
  for (;;) {
    while (stage_->test_hang.load(std::memory_order_relaxed))
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    const std::uint32_t token = stage_->doorbell().token();
    const Stage::Step s = stage_->step();
    stage_->last_step_ns.store(monotonic_ns(), std::memory_order_relaxed);
    if (s == Stage::Step::kFinished) break;
    if (s == Stage::Step::kWorked) {
      if (worked < kWarmupSteps && ++worked == kWarmupSteps) alloc_probe::tls_steady_stage = true;
      continue;
    }
    stage_->doorbell().wait(token, stage_->idle_wait_ns());
  }
  alloc_probe::tls_steady_stage = false;
  stage_->finish();
  stage_->finished.store(true, std::memory_order_release);
}

}  // namespace echosight

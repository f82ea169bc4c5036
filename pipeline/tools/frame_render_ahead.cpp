#include "pipeline/tools/frame_render_ahead.h"

namespace echosight {

FrameRenderAhead::FrameRenderAhead(FrameSource& source, std::size_t depth,
                                   std::function<void()> before_read)
    : source_(source),
      before_read_(std::move(before_read)),
      frame_bytes_(static_cast<std::size_t>(source.width()) *
                   static_cast<std::size_t>(source.height())),
      buffers_(new std::uint8_t[frame_bytes_ * (depth < 1 ? 1 : depth)]),
      ready_(depth < 1 ? 1 : depth, &ready_bell_, nullptr),
      free_(depth < 1 ? 1 : depth, &free_bell_, nullptr) {
  for (std::uint32_t i = 0; i < static_cast<std::uint32_t>(depth < 1 ? 1 : depth); ++i)
    (void)free_.try_push(i);
}

FrameRenderAhead::~FrameRenderAhead() { stop(); }

void FrameRenderAhead::start() {
  thread_ = std::thread([this] { render_loop(); });
}

void FrameRenderAhead::stop() noexcept {
  stop_.store(true, std::memory_order_relaxed);
  free_bell_.ring();
  if (thread_.joinable()) thread_.join();
}

void FrameRenderAhead::render_loop() noexcept {
  while (!stop_.load(std::memory_order_relaxed)) {
    const std::uint32_t token = free_bell_.token();
    const std::uint32_t* b = free_.front();
    if (b == nullptr) {
      free_bell_.wait(token, 50'000'000);
      continue;
    }
    Rendered* out = nullptr;
    while ((out = ready_.claim()) == nullptr && !stop_.load(std::memory_order_relaxed)) {
      // Full only of rejected frames (they hold no buffer) the consumer has not taken yet.
      std::this_thread::yield();
    }
    if (out == nullptr) return;
    out->buffer = *b;
    out->info = FrameInfo{};
    if (before_read_) before_read_();
    out->result = source_.read(buffers_.get() + frame_bytes_ * *b, &out->info);
    if (out->result == FrameSource::ReadResult::kFrame) free_.pop();
    const bool end = out->result == FrameSource::ReadResult::kEnd;
    ready_.publish();
    if (end) return;
  }
}

FrameSource::ReadResult FrameRenderAhead::next(const std::uint8_t** img, FrameInfo* info,
                                               TimeNs timeout_ns) noexcept {
  const std::uint32_t token = ready_bell_.token();
  Rendered* r = ready_.front();
  if (r == nullptr) {
    ready_bell_.wait(token, timeout_ns);
    r = ready_.front();
    if (r == nullptr) return FrameSource::ReadResult::kRetry;
  }
  const FrameSource::ReadResult result = r->result;
  *info = r->info;
  if (result == FrameSource::ReadResult::kFrame) {
    held_ = r->buffer;
    *img = buffers_.get() + frame_bytes_ * r->buffer;
  }
  if (result != FrameSource::ReadResult::kEnd) ready_.pop();  // kEnd stays: every call sees it
  return result;
}

void FrameRenderAhead::release() noexcept {
  if (held_ == UINT32_MAX) return;
  // The free ring has room for every buffer, so this push cannot fail.
  (void)free_.try_push(held_);
  held_ = UINT32_MAX;
}

}  // namespace echosight

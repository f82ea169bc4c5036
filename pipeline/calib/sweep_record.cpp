#include "pipeline/calib/sweep_record.h"

#include <atomic>
#include <chrono>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>

#include "pipeline/echo/echo_filter.h"
#include "pipeline/runtime/clock.h"

namespace echosight {

namespace {

// Reads poses until the source ends or `stop` is set (live: kRetry sleeps 1 ms).
void read_poses(PoseSource& src, SweepRecord* rec, const std::atomic<bool>* stop,
                std::atomic<TimeNs>* last_ns = nullptr) {
  PoseSample p;
  PoseReject why = PoseReject::kNone;
  for (;;) {
    if (stop && stop->load(std::memory_order_relaxed)) return;
    const PoseSource::ReadResult r = src.read(&p, &why, nullptr);
    if (r == PoseSource::ReadResult::kEnd) return;
    if (r == PoseSource::ReadResult::kRejected) {
      ++rec->poses_rejected;
      continue;
    }
    if (r == PoseSource::ReadResult::kRetry) {
      if (!stop) return;  // a replay that has nothing more now has nothing more at all
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      continue;
    }
    rec->poses.push_back(p);
    if (last_ns) last_ns->store(p.t_sample_ns, std::memory_order_relaxed);
  }
}

}  // namespace

SweepRecord record_sweep(FrameSource& frames, PoseSource& poses, const FanGeometry& fan,
                         const EchoFilterParams& echo_params, const SweepRecordOptions& o) {
  if (frames.width() != fan.image_width || frames.height() != fan.image_height)
    throw std::runtime_error(
        std::string("frames ") + frames.name() + ": frames are " + std::to_string(frames.width()) +
        "x" + std::to_string(frames.height()) + ", the fan geometry expects " +
        std::to_string(fan.image_width) + "x" + std::to_string(fan.image_height));
  SweepRecord rec;
  EchoFilter filter(fan, echo_params);
  const int beams = filter.beams();
  std::vector<Eigen::Vector2d> start(static_cast<std::size_t>(beams)),
      dir(static_cast<std::size_t>(beams));
  for (int b = 0; b < beams; ++b) {
    double sx, sy, dx, dy;
    fan.beam(b, beams, &sx, &sy, &dx, &dy);
    start[static_cast<std::size_t>(b)] = {sx, sy};
    dir[static_cast<std::size_t>(b)] = {dx, dy};
  }
  const bool live = frames.is_live() || poses.is_live();
  std::atomic<bool> stop{false};
  SweepRecord pose_rec;
  std::thread pose_thread;
  std::atomic<TimeNs> last_pose_ns{std::numeric_limits<TimeNs>::min()};
  if (live) pose_thread = std::thread([&] { read_poses(poses, &pose_rec, &stop, &last_pose_ns); });

  std::vector<std::uint8_t> img(static_cast<std::size_t>(fan.image_width) * fan.image_height);
  std::unique_ptr<Echo[]> echoes(new Echo[static_cast<std::size_t>(beams)]);
  FrameInfo info;
  EchoFrameStats stats;
  auto last_progress = std::chrono::steady_clock::now(), last_data = last_progress;
  const int keep = std::max(1, o.max_echoes_per_frame);
  for (;;) {
    const FrameSource::ReadResult r = frames.read(img.data(), &info);
    const auto now = std::chrono::steady_clock::now();
    if (r == FrameSource::ReadResult::kEnd) break;
    if (r == FrameSource::ReadResult::kRetry) {
      if (std::chrono::duration<double>(now - last_data).count() > o.live_wait_s) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      continue;
    }
    last_data = now;
    if (r == FrameSource::ReadResult::kRejected) {
      ++rec.frames_rejected;
      continue;
    }
    RecordedFrame f;
    f.t_s = seconds_from_ns(info.t_capture_ns);
    const std::uint32_t n = filter.process(img.data(), echoes.get(), &stats);
    const std::uint32_t step = (n + static_cast<std::uint32_t>(keep) - 1) / keep;
    for (std::uint32_t i = 0; i < n; i += std::max(1u, step)) {
      const Echo& e = echoes[i];
      const Eigen::Vector2d px = start[e.beam] + static_cast<double>(e.range_px) * dir[e.beam];
      f.echo.emplace_back(static_cast<float>(px.x()), static_cast<float>(px.y()));
    }
    rec.frames.push_back(std::move(f));
    if (o.progress && std::chrono::duration<double>(now - last_progress).count() >= 1.0) {
      last_progress = now;
      o.progress(rec.frames.size(), rec.frame_span_s());
    }
    if (o.duration_s > 0 && rec.frame_span_s() >= o.duration_s) break;
  }
  if (live) {
    // Poses until 0.2 s past the last frame (a live robot plays its motion in real time, while
    // a replayed frame source may have run ahead), or until none came for live_wait_s.
    const TimeNs want = rec.frames.empty() ? 0 : ns_from_seconds(rec.frames.back().t_s + 0.2);
    TimeNs seen = last_pose_ns.load();
    auto moved = std::chrono::steady_clock::now();
    while (seen < want) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      const auto now = std::chrono::steady_clock::now();
      const TimeNs s = last_pose_ns.load();
      if (s != seen) {
        seen = s;
        moved = now;
      } else if (std::chrono::duration<double>(now - moved).count() > o.live_wait_s) {
        break;
      }
      if (o.progress && std::chrono::duration<double>(now - last_progress).count() >= 1.0) {
        last_progress = now;
        o.progress(rec.frames.size(), rec.frame_span_s());
      }
    }
    stop.store(true);
    pose_thread.join();
    rec.poses = std::move(pose_rec.poses);
    rec.poses_rejected = pose_rec.poses_rejected;
  } else {
    read_poses(poses, &rec, nullptr);
  }
  if (o.progress) o.progress(rec.frames.size(), rec.frame_span_s());
  return rec;
}

}  // namespace echosight

#include "pipeline/record/recorder_stage.h"

#include <algorithm>
#include <cinttypes>
#include <cstdarg>
#include <cstdio>

#include "pipeline/mcap/ros2_messages.h"

namespace echosight {

namespace {

using mcap::ByteWriter;

constexpr const char* kPointFields[] = {"x", "y", "z", "intensity", "confidence"};
constexpr const char* kSceneFields[] = {"x", "y", "z", "intensity", "count"};

void point_values(const void* ctx, std::size_t i, float* out) {
  const PointXYZI& p = static_cast<const PointXYZI*>(ctx)[i];
  out[0] = p.x, out[1] = p.y, out[2] = p.z, out[3] = p.intensity, out[4] = p.confidence;
}

struct SceneView {
  const Voxel* voxels;
  std::size_t stride;
};

void voxel_values(const void* ctx, std::size_t i, float* out) {
  const SceneView& s = *static_cast<const SceneView*>(ctx);
  const Voxel& v = s.voxels[i * s.stride];
  out[0] = v.mean[0], out[1] = v.mean[1], out[2] = v.mean[2];
  out[3] = v.intensity_mean();
  out[4] = static_cast<float>(v.count);
}

// snprintf into a fixed buffer, text cut where it runs out (rare: 128 counters fit).
struct TextBuffer {
  char* data;
  std::size_t size, used = 0;
  __attribute__((format(printf, 2, 3))) void put(const char* fmt, ...) noexcept {
    if (used + 1 >= size) return;
    va_list ap;
    va_start(ap, fmt);
    const int n = std::vsnprintf(data + used, size - used, fmt, ap);
    va_end(ap);
    if (n > 0) used = std::min(size - 1, used + static_cast<std::size_t>(n));
  }
};

std::uint16_t channel_for(mcap::McapWriter* w, const mcap::Ros2Schema& s, const char* topic) {
  const std::uint16_t schema = w->add_schema(s.name, "ros2msg", s.text);
  return w->add_channel(schema, topic, "cdr");
}

}  // namespace

RecorderStage::RecorderStage(mcap::McapWriter* writer, const RecordParams& params,
                             const RecorderInputs& in)
    : Stage("recorder"),
      writer_(writer),
      params_(params),
      in_(in),
      flush_ns_(ns_from_seconds(params.flush_s)),
      status_period_ns_(ns_from_seconds(params.status_period_s)),
      scenes_(in.scenes, ns_from_seconds(params.scene_period_s)) {
  // One schema per channel: the file reads the same whichever channels a config leaves out.
  if (in_.frames) ch_frames_ = channel_for(writer, mcap::image_schema(), "/echosight/frames");
  if (in_.poses)
    ch_poses_ = channel_for(writer, mcap::pose_stamped_schema(), "/echosight/probe_pose");
  if (in_.can) ch_can_ = channel_for(writer, mcap::can_fd_frame_schema(), "/echosight/can");
  if (in_.points)
    ch_points_ = channel_for(writer, mcap::point_cloud2_schema(), "/echosight/frame_points");
  if (in_.scenes) ch_scenes_ = channel_for(writer, mcap::point_cloud2_schema(), "/echosight/scene");
  if (in_.status) ch_status_ = channel_for(writer, mcap::string_schema(), "/echosight/status");
  r_tap_full_ = counters_.add_reason("tap_full");
  r_too_large_ = counters_.add_reason("too_large");
  r_write_failed_ = counters_.add_reason("write_failed");
}

bool RecorderStage::note(bool ok, int reason_if_not) noexcept {
  counters_.count_in();
  if (ok) {
    counters_.count_out();
    return true;
  }
  if (writer_->failed()) {
    failed_.store(true, std::memory_order_release);
    counters_.count_drop(r_write_failed_);
  } else {
    counters_.count_drop(reason_if_not);
  }
  return false;
}

void RecorderStage::count_misses(const std::atomic<std::uint64_t>* missed,
                                 std::uint64_t* seen) noexcept {
  if (!missed) return;
  const std::uint64_t m = missed->load(std::memory_order_relaxed);
  if (m > *seen) {
    counters_.count_in(m - *seen);
    counters_.count_drop(r_tap_full_, m - *seen);
    *seen = m;
  }
}

void RecorderStage::count_tap_misses() noexcept {
  // What the producers could not hand over counts as the recorder's input, dropped.
  count_misses(in_.frames ? &in_.frames->missed : nullptr, &frame_misses_seen_);
  count_misses(in_.can ? &in_.can->missed : nullptr, &can_misses_seen_);
  count_misses(in_.points_missed, &point_misses_seen_);
  count_misses(in_.poses ? &in_.poses->missed : nullptr, &pose_misses_seen_);
}

bool RecorderStage::record_frame(const FrameMsg& f) noexcept {
  ByteWriter* w = writer_->begin_message(ch_frames_, static_cast<std::uint32_t>(f.source_index),
                                         static_cast<std::uint64_t>(f.t_capture_ns),
                                         static_cast<std::uint64_t>(f.t_grabbed_ns),
                                         mcap::image_bound(f.width, f.height));
  if (w == nullptr) return false;
  mcap::encode_image(w, f.t_capture_ns, f.width, f.height, in_.frames->copies.slot(f.slot));
  return writer_->end_message();
}

bool RecorderStage::record_pose(const PoseSample& p) noexcept {
  ByteWriter* w = writer_->begin_message(
      ch_poses_, static_cast<std::uint32_t>(p.seq), static_cast<std::uint64_t>(p.t_sample_ns),
      static_cast<std::uint64_t>(p.t_published_ns), mcap::pose_stamped_bound());
  if (w == nullptr) return false;
  mcap::encode_pose_stamped(w, p.t_sample_ns, p.position_m, p.orientation_xyzw);
  return writer_->end_message();
}

bool RecorderStage::record_can(const RawCanFrame& f) noexcept {
  ByteWriter* w = writer_->begin_message(ch_can_, f.id, static_cast<std::uint64_t>(f.rx_ns),
                                         static_cast<std::uint64_t>(f.rx_ns), 64 + f.len);
  if (w == nullptr) return false;
  mcap::encode_can_frame(w, f.rx_ns, f.id, f.flags, f.data, f.len);
  return writer_->end_message();
}

bool RecorderStage::record_points(const PointBatchMsg& b) noexcept {
  const FrameHeader& h = b.header;
  ByteWriter* w = writer_->begin_message(ch_points_, static_cast<std::uint32_t>(h.frame_seq),
                                         static_cast<std::uint64_t>(h.t_capture_ns),
                                         static_cast<std::uint64_t>(monotonic_ns()),
                                         mcap::point_cloud2_bound(h.count, 5));
  if (w == nullptr) return false;
  mcap::encode_point_cloud2(w, h.t_capture_ns, "base", h.count, point_values, b.points,
                            kPointFields, 5);
  return writer_->end_message();
}

bool RecorderStage::record_scene(const VoxelSnapshot& s) noexcept {
  const auto t =
      static_cast<std::uint64_t>(s.t_newest_capture_ns ? s.t_newest_capture_ns : s.t_copied_ns);
  // A scene larger than half a chunk is thinned at an even stride (the viewer's picture of the
  // map; the map itself is in the checkpoints).
  const std::size_t fit = (writer_->chunk_capacity() / 2) / 20;
  const SceneView view{s.voxels.get(), s.count > fit ? (s.count + fit - 1) / fit : 1};
  const std::size_t n = (s.count + view.stride - 1) / view.stride;
  ByteWriter* w = writer_->begin_message(ch_scenes_, static_cast<std::uint32_t>(s.epoch), t,
                                         static_cast<std::uint64_t>(s.t_copied_ns),
                                         mcap::point_cloud2_bound(n, 5));
  if (w == nullptr) return false;
  mcap::encode_point_cloud2(w, static_cast<std::int64_t>(t), "base", n, voxel_values, &view,
                            kSceneFields, 5);
  return writer_->end_message();
}

bool RecorderStage::record_status(const PipelineStatusMsg& s) noexcept {
  // JSON text (std_msgs/String): the sample's totals, every stage row and named counter.
  TextBuffer b{status_text_, sizeof status_text_};
  b.put("{\"t_ns\": %" PRId64 ", \"sample\": %" PRIu64 ", \"frames_in\": %" PRIu64
        ", \"frames_used\": %" PRIu64 ", \"frames_dropped\": %" PRIu64
        ", \"points_inserted\": %" PRIu64 ", \"end_to_end_p99_us\": %.1f, \"stages\": {",
        s.t_ns, s.sample, s.frames_in, s.frames_used, s.frames_dropped, s.points_inserted,
        s.end_to_end_p99_us);
  for (int i = 0; i < s.stage_count; ++i)
    b.put("%s\"%s\": {\"in\": %" PRIu64 ", \"out\": %" PRIu64 ", \"dropped\": %" PRIu64 "}",
          i ? ", " : "", s.stages[i].name, s.stages[i].in, s.stages[i].out, s.stages[i].dropped);
  b.put("}, \"counters\": {");
  for (int i = 0; i < s.counter_count; ++i)
    b.put("%s\"%s\": %" PRIu64, i ? ", " : "", s.counters[i].name, s.counters[i].value);
  const CalibHealthFigure& h = s.calib_health;
  b.put(
      "}, \"calib_health\": {\"enabled\": %s, \"state\": \"%s\", \"residual_mm\": %.4f, "
      "\"baseline_mm\": %.4f, \"ratio\": %.4f, \"passes\": %" PRIu64 ", \"cells_compared\": %u}}",
      h.enabled ? "true" : "false", calib_health_state_name(h.state), h.residual_mm, h.baseline_mm,
      h.ratio, h.passes, h.cells_compared);
  const std::size_t len = b.used;
  ByteWriter* w = writer_->begin_message(ch_status_, static_cast<std::uint32_t>(s.sample),
                                         static_cast<std::uint64_t>(s.t_ns),
                                         static_cast<std::uint64_t>(s.t_ns), len + 16);
  if (w == nullptr) return false;
  mcap::encode_string(w, std::string_view(status_text_, len));
  return writer_->end_message();
}

Stage::Step RecorderStage::step() noexcept {
  bool worked = false;
  const TimeNs now = monotonic_ns();
  count_tap_misses();
  // Bounded batches per step so a backlog in one input does not starve the others.
  if (in_.frames)
    for (int i = 0; i < 8; ++i) {
      FrameMsg* f = in_.frames->ring.front();
      if (f == nullptr) break;
      if (note(!failed() && record_frame(*f), r_too_large_))
        n_frames_.fetch_add(1, std::memory_order_relaxed);
      const std::uint32_t slot = f->slot;
      in_.frames->ring.pop();
      (void)in_.frames->copies.free_ring().try_push(slot);  // never full: one per copy
      worked = true;
    }
  if (in_.poses)
    for (int i = 0; i < 256; ++i) {
      PoseSample* p = in_.poses->ring.front();
      if (p == nullptr) break;
      if (note(!failed() && record_pose(*p), r_too_large_))
        n_poses_.fetch_add(1, std::memory_order_relaxed);
      in_.poses->ring.pop();
      worked = true;
    }
  if (in_.can)
    for (int i = 0; i < 512; ++i) {
      RawCanFrame* f = in_.can->ring.front();
      if (f == nullptr) break;
      if (note(!failed() && record_can(*f), r_too_large_))
        n_can_.fetch_add(1, std::memory_order_relaxed);
      in_.can->ring.pop();
      worked = true;
    }
  if (in_.points)
    for (int i = 0; i < 16; ++i) {
      PointBatchMsg* b = in_.points->front();
      if (b == nullptr) break;
      if (note(!failed() && record_points(*b), r_too_large_))
        n_points_.fetch_add(1, std::memory_order_relaxed);
      in_.points->pop();
      worked = true;
    }
  const bool acquisition_done = in_.upstream == nullptr || in_.upstream->finished.load();
  if (in_.scenes && !failed()) {
    if (const VoxelSnapshot* s = scenes_.poll(now, !acquisition_done)) {
      if (note(record_scene(*s), r_too_large_)) n_scenes_.fetch_add(1, std::memory_order_relaxed);
      worked = true;
    }
  }
  if (in_.status && !failed() && now >= next_status_ns_) {
    const PipelineStatusMsg* s = in_.status->read();
    if (s && s->sample != last_status_sample_) {
      last_status_sample_ = s->sample;
      next_status_ns_ = now + status_period_ns_;
      if (note(record_status(*s), r_too_large_)) n_status_.fetch_add(1, std::memory_order_relaxed);
      worked = true;
    }
  }
  // A chunk is closed at least every flush_s: what a crash can lose.
  if (!writer_->chunk_empty()) {
    if (chunk_opened_ns_ == 0) chunk_opened_ns_ = now;
    if (now - chunk_opened_ns_ >= flush_ns_) {
      if (!writer_->flush_chunk()) failed_.store(true, std::memory_order_release);
      chunk_opened_ns_ = 0;
      worked = true;
    }
  } else {
    chunk_opened_ns_ = 0;
  }
  if (worked) return Step::kWorked;
  const bool frames_done = !in_.frames || in_.frames->ring.drained();
  const bool poses_done =
      (!in_.poses || in_.poses->ring.drained()) && (!in_.can || in_.can->ring.front() == nullptr);
  const bool points_done = !in_.points || in_.points->drained();
  if (frames_done && poses_done && points_done && acquisition_done) {
    count_tap_misses();
    return Step::kFinished;
  }
  return Step::kIdle;
}

}  // namespace echosight

#include "pipeline/dds/dds_publisher_stage.h"

#include <algorithm>
#include <chrono>
#include <thread>

#include "pipeline/geometry/rigid.h"

namespace echosight::dds {

namespace {

// Polls `ready` every millisecond for up to a second; whether it became true.
template <class Ready>
bool wait_for(Ready&& ready) noexcept {
  for (int i = 0; i < 1000; ++i) {
    if (ready()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return ready();
}

void set_header(std_msgs_msg_dds__Header_* h, TimeNs wall_ns) noexcept {
  set_ros_time(wall_ns, &h->stamp);
  h->frame_id = const_cast<char*>(kBaseFrameId);
}

// `fields` has room for exactly N (its size is the spec table's: a field added to a layout
// cannot overrun it).
template <std::size_t N>
void init_cloud(sensor_msgs_msg_dds__PointCloud2_* c, const FieldSpec (&specs)[N],
                sensor_msgs_msg_dds__PointField_ (&fields)[N], std::uint32_t step) noexcept {
  fill_fields(specs, fields);
  c->header.frame_id = const_cast<char*>(kBaseFrameId);
  c->height = 1;
  c->fields._buffer = fields;
  c->fields._length = c->fields._maximum = N;
  c->fields._release = false;
  c->is_bigendian = false;
  c->point_step = step;
  c->is_dense = true;
  c->data._release = false;
}

ScenePoint scene_point(const Voxel& v, const VoxelLabels& labels) noexcept {
  return {v.mean[0],     v.mean[1], v.mean[2], v.intensity_mean(), v.count, labels.label_of(v.key),
          v.confidence()};
}

// The stamp of a result: the capture of the newest frame it saw, else (a source without
// capture stamps) when its snapshot was taken.
TimeNs result_stamp(TimeNs t_capture_ns, TimeNs t_snapshot_ns) noexcept {
  return t_capture_ns > 0 ? t_capture_ns : t_snapshot_ns;
}

}  // namespace

Participant make_participant(const DdsPublisherParams& params) {
  const auto domain = static_cast<dds_domainid_t>(params.domain_id);
  if (!params.security) return Participant(domain);
  const Qos q = secure_participant_qos(params.security_dir, params.security_identity);
  return Participant(domain, &q);
}

DdsPublisherStage::DdsPublisherStage(const DdsPublisherParams& params, const DdsPublisherInputs& in)
    : Stage("dds_publisher"),
      params_(params),
      tap_(in.tap),
      exchange_(in.exchange),
      status_(in.status),
      upstream_(in.upstream),
      final_map_(in.final_map),
      probe_to_flange_(in.probe_to_flange),
      participant_(make_participant(params)),
      frame_topic_(participant_, &sensor_msgs_msg_dds__PointCloud2__desc, kFramePointsTopic),
      scene_topic_(participant_, &sensor_msgs_msg_dds__PointCloud2__desc, kSceneTopic),
      pose_topic_(participant_, &geometry_msgs_msg_dds__PoseStamped__desc, kProbePoseTopic),
      status_topic_(participant_, &echosight_msg_dds__PipelineStatus__desc, kStatusTopic),
      detected_topic_(participant_, &echosight_msg_dds__DetectedObjects__desc,
                      kDetectedObjectsTopic),
      completed_topic_(participant_, &echosight_msg_dds__CompletedObjects__desc,
                       kCompletedObjectsTopic),
      segmentation_topic_(participant_, &sensor_msgs_msg_dds__PointCloud2__desc,
                          kSegmentationTopic),
      completed_cloud_topic_(participant_, &sensor_msgs_msg_dds__PointCloud2__desc,
                             kCompletedObjectTopic),
      frame_writer_(participant_, frame_topic_, frame_points_qos(params.frame_points_history)),
      scene_writer_(participant_, scene_topic_, scene_qos()),
      pose_writer_(participant_, pose_topic_, pose_qos()),
      status_writer_(participant_, status_topic_, status_qos()),
      detected_writer_(participant_, detected_topic_, results_qos()),
      completed_writer_(participant_, completed_topic_, results_qos()),
      segmentation_writer_(participant_, segmentation_topic_, results_qos()),
      completed_cloud_writer_(participant_, completed_cloud_topic_, results_qos()),
      scene_labels_(std::max<std::size_t>(params.segmentation_points, 1)),
      scene_period_ns_(params.scene_rate_hz > 0 ? ns_from_seconds(1.0 / params.scene_rate_hz) : 0),
      status_period_ns_(ns_from_seconds(1.0 / std::max(params.status_rate_hz, 1e-3))) {
  tap_->attach(&doorbell(), nullptr);
  if (params.frame_trace) {
    trace_topic_ = Topic(participant_, &echosight_msg_dds__FrameTrace__desc, kFrameTraceTopic);
    trace_writer_ = Writer<echosight_msg_dds__FrameTrace_>(
        participant_, trace_topic_, frame_points_qos(params.frame_points_history));
  }
  write_failed_ = counters_.add_reason("write_failed");
  init_cloud(&frame_msg_, kFramePointFields, frame_fields_, kFramePointStep);
  init_cloud(&scene_msg_, kScenePointFields, scene_fields_, kScenePointStep);
  scene_capacity_ = final_map_ ? final_map_->max_voxels() : 0;
  scene_points_.reset(new ScenePoint[scene_capacity_]);
  scene_msg_.data._buffer = reinterpret_cast<std::uint8_t*>(scene_points_.get());
  scene_msg_.data._maximum = static_cast<std::uint32_t>(scene_capacity_ * sizeof(ScenePoint));
  clusters_ = std::make_unique<ClusterFilter>(
      std::max(scene_capacity_, exchange_ ? exchange_->capacity() : 0), in.clusters);
  init_cloud(&seg_msg_, kLabelPointFields, label_fields_, kLabelPointStep);
  label_points_.reset(new LabelPoint[std::max<std::size_t>(params.segmentation_points, 1)]);
  seg_msg_.data._buffer = reinterpret_cast<std::uint8_t*>(label_points_.get());
  seg_msg_.data._maximum = static_cast<std::uint32_t>(params.segmentation_points * kLabelPointStep);
  init_cloud(&completed_object_.points, kCompletedPointFields, completed_fields_,
             kCompletedPointStep);
  completed_msg_.header.frame_id = const_cast<char*>(kBaseFrameId);
  completed_msg_.objects._buffer = &completed_object_;
  completed_msg_.objects._maximum = 1;
  completed_msg_.objects._release = false;
  detected_msg_.header.frame_id = const_cast<char*>(kBaseFrameId);
  detected_msg_.objects._buffer = &detected_object_;
  detected_msg_.objects._maximum = 1;
  detected_msg_.objects._release = false;
  pose_msg_.header.frame_id = const_cast<char*>(kBaseFrameId);
  status_msg_.header.frame_id = const_cast<char*>(kBaseFrameId);
  status_msg_.calib_health.state = const_cast<char*>("unknown");
  status_msg_.calib_health.reason = const_cast<char*>("");

  status_msg_.stages._buffer = stage_status_.data();
  status_msg_.stages._maximum = static_cast<std::uint32_t>(stage_status_.size());
  status_msg_.stages._length = 0;
  status_msg_.rings._buffer = ring_status_.data();
  status_msg_.rings._maximum = static_cast<std::uint32_t>(ring_status_.size());
  status_msg_.rings._length = 0;
  status_msg_.counters._buffer = counter_status_.data();
  status_msg_.counters._maximum = static_cast<std::uint32_t>(counter_status_.size());
  status_msg_.counters._length = 0;
}

void DdsPublisherStage::count_write(dds_return_t rc) noexcept {
  if (rc != DDS_RETCODE_OK) counters_.count_drop(write_failed_);
}

void DdsPublisherStage::publish_batch(const PointBatchMsg& b) noexcept {
  const FrameHeader& h = b.header;
  const TimeNs wall = wall_.to_wall(h.t_capture_ns);
  set_ros_time(wall, &frame_msg_.header.stamp);
  frame_msg_.width = h.count;
  frame_msg_.row_step = h.count * kFramePointStep;
  // PointXYZI is the frame layout: the ring slot is the sample's data, no copy.
  frame_msg_.data._buffer = reinterpret_cast<std::uint8_t*>(const_cast<PointXYZI*>(b.points));
  frame_msg_.data._length = frame_msg_.data._maximum = h.count * kFramePointStep;
  // Stamped before the write: the reader may take the sample before dds_write returns here.
  const TimeNs t_write = monotonic_ns();
  const dds_return_t rc = frame_writer_.write(frame_msg_);
  count_write(rc);
  if (rc == DDS_RETCODE_OK)
    batches_.store(batches_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  if (trace_writer_) publish_trace(b, t_write);

  const Eigen::Isometry3d probe_to_base =
      isometry_from(h.tracked_to_base_position_m, h.tracked_to_base_xyzw) * probe_to_flange_;
  const Eigen::Quaterniond q(probe_to_base.linear());
  set_header(&pose_msg_.header, wall);
  pose_msg_.pose.position = {probe_to_base.translation().x(), probe_to_base.translation().y(),
                             probe_to_base.translation().z()};
  pose_msg_.pose.orientation = {q.x(), q.y(), q.z(), q.w()};
  count_write(pose_writer_.write(pose_msg_));
}

void DdsPublisherStage::publish_trace(const PointBatchMsg& b, TimeNs t_write) noexcept {
  const FrameHeader& h = b.header;
  trace_msg_.frame_seq = h.frame_seq;
  trace_msg_.capture_ns = h.t_capture_ns;
  trace_msg_.grabbed_ns = h.trace.grabbed_ns;
  trace_msg_.synced_ns = h.trace.synced_ns;
  trace_msg_.echoed_ns = h.trace.echoed_ns;
  trace_msg_.projected_ns = h.trace.projected_ns;
  trace_msg_.hashed_ns = h.trace.hashed_ns;
  trace_msg_.write_ns = t_write;
  trace_msg_.points = h.count;
  count_write(trace_writer_.write(trace_msg_));
}

void DdsPublisherStage::publish_scene(const VoxelSnapshot& s) noexcept {
  const std::size_t kept = clusters_->apply(s.voxels.get(), s.count);
  const std::size_t n = std::min(kept, scene_capacity_);
  for (std::size_t i = 0; i < n; ++i)
    scene_points_[i] = scene_point(s.voxels[clusters_->kept()[i]], scene_labels_);
  publish_scene_points(n, s.t_copied_ns);
}

void DdsPublisherStage::publish_scene_points(std::size_t n, TimeNs t_ns) noexcept {
  set_header(&scene_msg_.header, wall_.to_wall(t_ns));
  scene_msg_.width = static_cast<std::uint32_t>(n);
  scene_msg_.row_step = static_cast<std::uint32_t>(n * kScenePointStep);
  scene_msg_.data._length = static_cast<std::uint32_t>(n * kScenePointStep);
  const dds_return_t rc = scene_writer_.write(scene_msg_);
  count_write(rc);
  if (rc == DDS_RETCODE_OK)
    scenes_.store(scenes_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  last_voxels_ = n;
}

void DdsPublisherStage::publish_status(TimeNs now) noexcept {
  // The graph's newest status sample (sampled on the main thread, drops by reason before the
  // totals); nothing is published before the first.
  const PipelineStatusMsg* p = status_ ? status_->read() : nullptr;
  if (!p) return;
  set_header(&status_msg_.header, wall_.to_wall(now));
  status_msg_.frames_in = p->frames_in;
  status_msg_.frames_used = p->frames_used;
  status_msg_.frames_dropped = p->frames_dropped;
  status_msg_.points_inserted = p->points_inserted;
  status_msg_.voxels = last_voxels_;
  status_msg_.batches_published = batches_published();
  status_msg_.batches_not_published = p->batches_not_published;
  status_msg_.scenes_published = scenes_published();
  status_msg_.end_to_end_p50_us = p->end_to_end_p50_us;
  status_msg_.end_to_end_p99_us = p->end_to_end_p99_us;
  status_msg_.end_to_end_max_us = p->end_to_end_max_us;
  status_msg_.inference_budget_used = results_ ? results_->last_cycle().budget_used : 0.0;
  const double dt = prev_status_ns_ ? seconds_from_ns(now - prev_status_ns_) : 0.0;
  const int ns = std::min<int>(p->stage_count, static_cast<int>(stage_status_.size()));
  for (int i = 0; i < ns; ++i) {
    const StageStatusRow& r = p->stages[i];
    auto& st = stage_status_[static_cast<std::size_t>(i)];
    st.name = const_cast<char*>(r.name);
    st.frames_in = r.in;
    st.frames_out = r.out;
    st.dropped = r.dropped;
    const std::uint64_t prev = prev_in_[static_cast<std::size_t>(i)];
    st.rate_hz = dt > 0 && r.in >= prev ? static_cast<double>(r.in - prev) / dt : 0.0;
    prev_in_[static_cast<std::size_t>(i)] = r.in;
    st.service_p50_us = r.service_p50_us;
    st.service_p99_us = r.service_p99_us;
    st.service_max_us = r.service_max_us;
    st.idle_s = r.last_step_ns ? seconds_from_ns(now - r.last_step_ns) : 0.0;
  }
  status_msg_.stages._length = static_cast<std::uint32_t>(ns);
  const int nr = std::min<int>(p->ring_count, PipelineStatusMsg::kMaxRings);
  for (int i = 0; i < nr; ++i) {
    const RingStatusRow& r = p->rings[i];
    ring_status_[static_cast<std::size_t>(i)] = {
        const_cast<char*>(r.name), static_cast<std::uint32_t>(r.capacity),
        static_cast<std::uint32_t>(r.depth), static_cast<std::uint32_t>(r.high_water)};
  }
  ring_status_[static_cast<std::size_t>(nr)] = {
      const_cast<char*>("dds_tap"), static_cast<std::uint32_t>(tap_->capacity()),
      static_cast<std::uint32_t>(tap_->size()), static_cast<std::uint32_t>(tap_->high_water())};
  status_msg_.rings._length = static_cast<std::uint32_t>(nr + 1);
  const int nc = std::min<int>(p->counter_count, static_cast<int>(counter_status_.size()));
  for (int i = 0; i < nc; ++i)
    counter_status_[static_cast<std::size_t>(i)] = {const_cast<char*>(p->counters[i].name),
                                                    p->counters[i].value};
  status_msg_.counters._length = static_cast<std::uint32_t>(nc);
  const CalibHealthFigure& h = p->calib_health;
  auto& ch = status_msg_.calib_health;
  ch.enabled = h.enabled;
  ch.state = const_cast<char*>(calib_health_state_name(h.state));
  ch.reason = const_cast<char*>(h.state == CalibHealthState::kUnknown ? h.reason : "");
  ch.drifting = h.drifting;
  ch.residual_mm = h.residual_mm;
  ch.baseline_mm = h.baseline_mm;
  ch.ratio = h.ratio;
  ch.peak_ratio = h.peak_ratio;
  ch.thickness_mm = h.thickness_mm;
  ch.passes = h.passes;
  ch.cells_compared = h.cells_compared;
  ch.evaluations = h.evaluations;
  ch.drift_evaluations = h.drift_evaluations;
  count_write(status_writer_.write(status_msg_));
  statuses_.store(statuses_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  prev_status_ns_ = now;
}

void DdsPublisherStage::publish_segmentation(const SegmentationMsg& m) noexcept {
  const std::size_t n = std::min(m.count, params_.segmentation_points);
  for (std::size_t i = 0; i < n; ++i)
    label_points_[i] = {m.xyz[3 * i], m.xyz[3 * i + 1], m.xyz[3 * i + 2], m.labels[i]};
  if (m.keys) scene_labels_.assign(m.keys, m.labels, m.count);
  const TimeNs wall = wall_.to_wall(result_stamp(m.t_capture_ns, m.t_snapshot_ns));
  set_header(&seg_msg_.header, wall);
  seg_msg_.width = static_cast<std::uint32_t>(n);
  seg_msg_.row_step = static_cast<std::uint32_t>(n * kLabelPointStep);
  seg_msg_.data._length = static_cast<std::uint32_t>(n * kLabelPointStep);
  const dds_return_t rc = segmentation_writer_.write(seg_msg_);
  set_header(&detected_msg_.header, wall);
  detected_msg_.objects._length = m.object_count > 0 ? 1 : 0;
  if (m.object_count > 0) {
    const SegmentedObject& o = m.objects[0];
    detected_object_.id = o.id;
    detected_object_.label = o.label;
    detected_object_.score = o.score;
    detected_object_.centroid = {o.centroid[0], o.centroid[1], o.centroid[2]};
    detected_object_.extent = {o.extent[0], o.extent[1], o.extent[2]};
  }
  const dds_return_t rc2 = detected_writer_.write(detected_msg_);
  count_write(rc);
  count_write(rc2);
  if (rc == DDS_RETCODE_OK && rc2 == DDS_RETCODE_OK)
    segmentations_.store(segmentations_.load(std::memory_order_relaxed) + 1,
                         std::memory_order_relaxed);
}

void DdsPublisherStage::publish_completion(const CompletedObjectMsg& m) noexcept {
  const TimeNs wall = wall_.to_wall(result_stamp(m.t_capture_ns, m.t_snapshot_ns));
  set_header(&completed_msg_.header, wall);
  set_header(&completed_object_.points.header, wall);
  completed_object_.id = m.id;
  completed_object_.label = m.label;
  const std::size_t n = std::min(m.count, completed_points_.size());
  for (std::size_t i = 0; i < n; ++i)
    completed_points_[i] = {m.xyz[3 * i],
                            m.xyz[3 * i + 1],
                            m.xyz[3 * i + 2],
                            m.labels ? m.labels[i] : 0u,
                            static_cast<std::uint8_t>(m.measured ? m.measured[i] : 0),
                            {0, 0, 0}};
  sensor_msgs_msg_dds__PointCloud2_& c = completed_object_.points;
  const auto bytes = static_cast<std::uint32_t>(n * kCompletedPointStep);
  c.width = static_cast<std::uint32_t>(n);
  c.row_step = bytes;
  c.data._buffer = reinterpret_cast<std::uint8_t*>(completed_points_.data());
  c.data._length = c.data._maximum = bytes;
  completed_msg_.objects._length = 1;
  const dds_return_t rc = completed_writer_.write(completed_msg_);
  // The same cloud alone, for ROS 2 tools that do not know CompletedObjects_.
  const dds_return_t rc2 = completed_cloud_writer_.write(c);
  count_write(rc);
  count_write(rc2);
  if (rc == DDS_RETCODE_OK)
    completions_.store(completions_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
}

void DdsPublisherStage::attach_inference(InferenceResults* results) noexcept {
  results_ = results;
  if (results_) {
    results_->attach_consumer(&doorbell());
    completed_points_.resize(results_->max_completed_points());
  }
}

bool DdsPublisherStage::publish_inference() noexcept {
  if (!results_) return false;
  if (const SegmentationMsg* m = results_->next_segmentation()) {
    publish_segmentation(*m);
    results_->done_segmentation();
    return true;
  }
  if (const CompletedObjectMsg* m = results_->next_completion()) {
    publish_completion(*m);
    results_->done_completion();
    return true;
  }
  return false;
}

Stage::Step DdsPublisherStage::step() noexcept {
  if (PointBatchMsg* b = tap_->front()) {
    const TimeNs t0 = monotonic_ns();
    counters_.count_in();
    publish_batch(*b);
    tap_->pop();
    counters_.count_out();
    counters_.service.record(monotonic_ns() - t0);
    return Step::kWorked;
  }
  if (publish_inference()) return Step::kWorked;
  const TimeNs now = monotonic_ns();
  if (scene_period_ns_ > 0) {
    if (!scene_requested_ && now >= next_scene_ns_) {
      exchange_->request();
      scene_requested_ = true;
      next_scene_ns_ = now + scene_period_ns_;
    } else if (scene_requested_ && !exchange_->pending()) {
      scene_requested_ = false;
      const VoxelSnapshot* s = exchange_->latest();
      if (s && s->epoch != last_epoch_) {
        last_epoch_ = s->epoch;
        publish_scene(*s);
        return Step::kWorked;
      }
    }
  }
  if (now >= next_status_ns_) {
    next_status_ns_ = now + status_period_ns_;
    publish_status(now);
    return Step::kWorked;
  }
  return tap_->drained() && (!results_ || results_->drained()) ? Step::kFinished : Step::kIdle;
}

void DdsPublisherStage::finish() noexcept {
  // The tap closes in the hash stage's finish(), just before it marks itself finished; once it
  // has, the map is final and may be read directly: publish it, so the last scene is complete.
  const bool done =
      upstream_ && wait_for([this] { return upstream_->finished.load(std::memory_order_acquire); });
  if (done && final_map_) {
    const std::size_t n = std::min(clusters_->apply_map(*final_map_), scene_capacity_);
    for (std::size_t i = 0; i < n; ++i)
      scene_points_[i] = scene_point(final_map_->stored(clusters_->kept()[i]), scene_labels_);
    publish_scene_points(n, monotonic_ns());
  }
  // The last status: the graph's first sample taken after acquisition finished (the main
  // thread takes one as soon as it sees the map is final), so its counts are the run's totals.
  if (status_)
    (void)wait_for([this] {
      const PipelineStatusMsg* p = status_->read();
      return p && p->acquisition_finished;
    });
  publish_status(monotonic_ns());
}

}  // namespace echosight::dds

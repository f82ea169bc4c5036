#include "pipeline/graph/pipeline.h"

#include <algorithm>
#include <cinttypes>

#include "pipeline/output/json_writer.h"
#include "pipeline/runtime/process_memory.h"
#include "pipeline/voxel/cluster_filter.h"

namespace echosight {

template <class T>
Pipeline::RingNode Pipeline::ring_node(const char* name, const SpscRing<T>* ring) noexcept {
  return {name, ring, [](const char* n, const void* r) noexcept {
            const auto* q = static_cast<const SpscRing<T>*>(r);
            return RingStatusRow{n, q->capacity(), q->size(), q->high_water()};
          }};
}

Pipeline::Pipeline(const Config& config, std::unique_ptr<FrameSource> frames,
                   std::unique_ptr<PoseSource> poses, bool pace, bool realtime)
    : config_(config),
      frames_(std::move(frames)),
      poses_(std::move(poses)),
      realtime_(realtime),
      pace_(pace) {
  const FanGeometry& fan = config_.fan;
  if (frames_->width() != fan.image_width || frames_->height() != fan.image_height)
    throw std::runtime_error("frames are " + std::to_string(frames_->width()) + "x" +
                             std::to_string(frames_->height()) + " but fan.image_size_px is " +
                             std::to_string(fan.image_width) + "x" +
                             std::to_string(fan.image_height));

  echo_filter_ = std::make_unique<EchoFilter>(fan, config_.echo);
  back_projector_ = std::make_unique<BackProjector>(fan, config_.echo.beams, config_.image_to_probe,
                                                    config_.probe_to_flange);
  hash_ = std::make_unique<VoxelHash>(static_cast<std::size_t>(config_.voxel.capacity),
                                      config_.voxel.size_m, config_.voxel.max_load_factor,
                                      config_.voxel.occupancy);
  if (config_.voxel.occupancy.enabled) {
    const auto beams = static_cast<std::size_t>(config_.echo.beams);
    std::unique_ptr<float[]> r0(new float[beams]), r1(new float[beams]);
    for (std::size_t b = 0; b < beams; ++b)
      if (!echo_filter_->beam_search_range_px(static_cast<int>(b), &r0[b], &r1[b]))
        r0[b] = 1, r1[b] = 0;  // searches nothing: no ray
    back_projector_->enable_rays(r0.get(), r1.get());
    carver_ = std::make_unique<RayCarver>(config_.voxel.occupancy, config_.voxel.size_m);
  }
  scratch_.reset(new std::uint8_t[static_cast<std::size_t>(fan.image_width) * fan.image_height]);

  const auto slots = static_cast<std::uint32_t>(config_.rings.frames);
  frames_ring_ = std::make_unique<SpscRing<FrameMsg>>(slots);
  poses_ring_ = std::make_unique<SpscRing<PoseSample>>(config_.rings.poses);
  synced_ring_ = std::make_unique<SpscRing<SyncedFrameMsg>>(config_.rings.synced);
  echoes_ring_ = std::make_unique<SpscRing<EchoBatchMsg>>(config_.rings.echoes);
  points_ring_ = std::make_unique<SpscRing<PointBatchMsg>>(config_.rings.points);

  grabber_ = std::make_unique<GrabberStage>(frames_.get(), nullptr, frames_ring_.get(), pace,
                                            &stop_, scratch_.get());
  pose_reader_ = std::make_unique<PoseReaderStage>(poses_.get(), poses_ring_.get(), pace, &stop_);
  synchronizer_ = std::make_unique<SynchronizerStage>(config_.sync, frames_ring_.get(),
                                                      poses_ring_.get(), synced_ring_.get(),
                                                      frames_->is_live(), poses_->is_live());
  pool_ = std::make_unique<FramePool>(slots, fan.image_width, fan.image_height,
                                      &grabber_->doorbell(), nullptr);
  grabber_->set_pool(pool_.get());
  echo_stage_ = std::make_unique<EchoFilterStage>(echo_filter_.get(), pool_.get(),
                                                  synced_ring_.get(), echoes_ring_.get());
  pool_->free_ring().attach(&grabber_->doorbell(), &echo_stage_->doorbell());
  back_stage_ = std::make_unique<BackProjectorStage>(back_projector_.get(), echoes_ring_.get(),
                                                     points_ring_.get());
  hash_stage_ = std::make_unique<VoxelHashStage>(hash_.get(), points_ring_.get());
  if (carver_) hash_stage_->set_carver(carver_.get());

  frames_ring_->attach(&synchronizer_->doorbell(), &grabber_->doorbell());
  poses_ring_->attach(&synchronizer_->doorbell(), &pose_reader_->doorbell());
  synced_ring_->attach(&echo_stage_->doorbell(), &synchronizer_->doorbell());
  echoes_ring_->attach(&back_stage_->doorbell(), &echo_stage_->doorbell());
  points_ring_->attach(&hash_stage_->doorbell(), &back_stage_->doorbell());

  Stage* own[] = {grabber_.get(),    pose_reader_.get(), synchronizer_.get(),
                  echo_stage_.get(), back_stage_.get(),  hash_stage_.get()};
  static_assert(std::size(own) == 6);
  for (std::size_t i = 0; i < std::size(own); ++i)
    nodes_.push_back({own[i], config_.thread(kStageThreadNames[i]), true});
  ring_nodes_ = {ring_node("frames", frames_ring_.get()), ring_node("poses", poses_ring_.get()),
                 ring_node("synced", synced_ring_.get()), ring_node("echoes", echoes_ring_.get()),
                 ring_node("points", points_ring_.get())};
  // The live calibration health figure: off the acquisition path on its own thread, fed by a
  // points tap (lossless in an unpaced replay, so the figure is a function of the input).
  if (config_.calib_health.enabled) {
    const bool lossless = !pace_ && !frames_->is_live() && !poses_->is_live();
    SpscRing<PointBatchMsg>* tap =
        add_points_tap(static_cast<std::size_t>(config_.calib_health.tap_depth), lossless);
    health_ =
        std::make_unique<CalibHealthStage>(config_.calib_health, tap, hash_stage_->tap_misses(tap));
    tap->attach(&health_->doorbell(), &hash_stage_->doorbell());
    add_stage(health_.get(), config_.thread("health"));
  }
}

Pipeline::~Pipeline() {
  request_stop();
  join();
}

std::vector<const Stage*> Pipeline::stages() const {
  std::vector<const Stage*> out;
  for (const StageNode& n : nodes_)
    if (n.own) out.push_back(n.stage);
  return out;
}

void Pipeline::start() {
  // One time base: shift every replayed timeline so its first sample lands just after start.
  // Here, not at construction: what is set up in between (DDS matching, the worker's weights
  // and warm-up) would otherwise eat the lead and make a paced replay's first frames late.
  std::optional<TimeNs> first;
  for (auto t : {frames_->first_timestamp_ns(), poses_->first_timestamp_ns()})
    if (t && (!first || *t < *first)) first = t;
  const TimeNs lead = 200'000'000;  // lets the threads come up before the first paced sample
  const TimeNs shift = monotonic_ns() + lead - first.value_or(0);
  frames_->set_time_shift(shift);
  poses_->set_time_shift(shift);

  // The counter board first: the extra stages (the DDS publisher reads it) start below.
  for (const StageNode& n : nodes_) {
    const StageCounters& c = n.stage->counters();
    board_stages_.push_back({n.stage, board_.size()});
    for (int i = 0; i < c.reason_count(); ++i)
      board_.add(std::string(c.name()) + "." + c.reason_name(i));
  }
  board_frames_first_ = board_.size();
  for (const auto& [name, v] : frames_->source_counters())
    board_.add("frames." + name), ++board_frames_n_;
  board_poses_first_ = board_.size();
  for (const auto& [name, v] : poses_->source_counters())
    board_.add("poses." + name), ++board_poses_n_;
  board_memory_first_ = board_.add("process.rss_kib");
  board_.add("process.heap_in_use_kib");
  board_.add("process.heap_free_kib");
  sample_counters();
  for (const StageNode& n : nodes_) {
    ThreadSpec spec = n.thread;
    spec.realtime = spec.realtime && realtime_;
    runners_.push_back(std::make_unique<StageRunner>(n.stage, spec));
  }
  // Consumers first (the extra stages, then the pipeline backwards), so nothing is produced
  // before its reader runs.
  for (std::size_t i = 0; i < nodes_.size(); ++i)
    if (!nodes_[i].own) runners_[i]->start();
  for (std::size_t i = nodes_.size(); i-- > 0;)
    if (nodes_[i].own) runners_[i]->start();
}

void Pipeline::sample_counters() {
  for (const BoardStage& b : board_stages_) {
    const StageCounters& c = b.stage->counters();
    for (int i = 0; i < c.reason_count(); ++i) board_.set(b.first + i, c.drops(i));
  }
  const auto fc = frames_->source_counters();
  for (int i = 0; i < board_frames_n_ && i < static_cast<int>(fc.size()); ++i)
    board_.set(board_frames_first_ + i, fc[static_cast<std::size_t>(i)].second);
  const auto pc = poses_->source_counters();
  for (int i = 0; i < board_poses_n_ && i < static_cast<int>(pc.size()); ++i)
    board_.set(board_poses_first_ + i, pc[static_cast<std::size_t>(i)].second);
  // Memory once a second: walking the malloc arenas takes their locks.
  const TimeNs now = monotonic_ns();
  if (board_memory_first_ >= 0 && now >= next_memory_ns_) {
    const ProcessMemory m = sample_process_memory();
    board_.set(board_memory_first_, m.rss_kib);
    board_.set(board_memory_first_ + 1, m.heap_in_use_kib);
    board_.set(board_memory_first_ + 2, m.heap_free_kib);
    next_memory_ns_ = now + kNsPerSecond;
  }
}

SpscRing<PointBatchMsg>* Pipeline::add_points_tap(std::size_t depth, bool lossless) {
  taps_.push_back(std::make_unique<SpscRing<PointBatchMsg>>(depth));
  hash_stage_->add_tap(taps_.back().get(), lossless);
  return taps_.back().get();
}

VoxelSnapshotExchange* Pipeline::add_snapshot_exchange(bool all_voxels, int buffers) {
  exchanges_.push_back(
      std::make_unique<VoxelSnapshotExchange>(hash_->max_voxels(), all_voxels, buffers));
  hash_stage_->add_exchange(exchanges_.back().get());
  return exchanges_.back().get();
}

std::size_t Pipeline::restore_map(const std::vector<Voxel>& voxels, std::uint32_t last_frame,
                                  std::size_t* refused) {
  std::size_t n = 0;
  for (const Voxel& v : voxels) n += hash_->restore(v);
  *refused = voxels.size() - n;
  hash_stage_->set_frame_offset(last_frame + 1);
  return n;
}

FrameRecordTap* Pipeline::add_frame_record_tap(std::uint32_t slots) {
  frame_taps_.push_back(std::make_unique<FrameRecordTap>(slots, frames_->width(), frames_->height(),
                                                         !pace_ && !frames_->is_live()));
  frame_taps_.back()->copies.free_ring().attach(&grabber_->doorbell(), nullptr);
  grabber_->add_frame_tap(frame_taps_.back().get());
  return frame_taps_.back().get();
}

FrameRecordTap* Pipeline::add_frame_view_tap(std::uint32_t slots) {
  frame_taps_.push_back(
      std::make_unique<FrameRecordTap>(slots, frames_->width(), frames_->height(), false));
  grabber_->add_frame_tap(frame_taps_.back().get());
  return frame_taps_.back().get();
}

PoseRecordTap* Pipeline::add_pose_record_tap(std::size_t depth) {
  pose_record_tap_ = std::make_unique<PoseRecordTap>(depth, !pace_ && !poses_->is_live());
  // The recorder polls its taps (nothing waits on it); a lossless pose reader waits on its pops.
  pose_record_tap_->ring.attach(nullptr, &pose_reader_->doorbell());
  pose_reader_->set_record_tap(pose_record_tap_.get());
  return pose_record_tap_.get();
}

CanRecordTap* Pipeline::add_can_record_tap(std::size_t depth) {
  auto tap = std::make_unique<CanRecordTap>(depth);
  if (!poses_->set_can_record_tap(tap.get())) return nullptr;
  can_record_tap_ = std::move(tap);
  return can_record_tap_.get();
}

void Pipeline::add_stage(Stage* stage, const ThreadSpec& spec) {
  nodes_.push_back({stage, spec, false});
}

void Pipeline::add_summary_section(std::string key, std::function<std::string()> json) {
  summary_sections_.emplace_back(std::move(key), std::move(json));
}

LatestValue<PipelineStatusMsg>* Pipeline::add_status_feed() {
  status_feeds_.push_back(std::make_unique<LatestValue<PipelineStatusMsg>>());
  return status_feeds_.back().get();
}

const PipelineStatusMsg& Pipeline::publish_status() {
  PipelineStatusMsg& m = status_;
  // Drops by reason first (the counter board), then the totals: a frame dropped in between
  // shows in the total only, so in - used - (sum of the reasons) >= 0 in every sample.
  sample_counters();
  const FrameTotals t = frame_totals();
  m.t_ns = monotonic_ns();
  ++m.sample;
  m.frames_in = t.in;
  m.frames_used = t.used;
  m.frames_dropped = t.dropped;
  m.frames_expected = frames_expected();
  m.points_inserted = hash_stage_->points_inserted();
  m.batches_not_published = hash_stage_->tap_full();
  const LatencyHistogram& e = hash_stage_->end_to_end;
  m.end_to_end_p50_us = e.percentile_ns(0.5) / 1e3;
  m.end_to_end_p99_us = e.percentile_ns(0.99) / 1e3;
  m.end_to_end_max_us = e.max_ns() / 1e3;
  m.acquisition_finished = hash_stage_->finished.load(std::memory_order_acquire);
  if (health_) {
    if (const CalibHealthFigure* h = health_->latest().read()) m.calib_health = *h;
  }
  m.stage_count = 0;
  for (const StageNode& n : nodes_) {
    if (m.stage_count == PipelineStatusMsg::kMaxStages) break;
    const StageCounters& c = n.stage->counters();
    StageStatusRow& r = m.stages[m.stage_count++];
    r.name = n.stage->name();
    r.in = c.in();
    r.out = c.out();
    r.dropped = c.total_drops();
    r.service_p50_us = c.service.percentile_ns(0.5) / 1e3;
    r.service_p99_us = c.service.percentile_ns(0.99) / 1e3;
    r.service_max_us = c.service.max_ns() / 1e3;
    r.finished = n.stage->finished.load(std::memory_order_acquire);
    r.watched = n.stage->watched();
    r.last_step_ns = n.stage->last_step_ns.load(std::memory_order_relaxed);
  }
  m.ring_count = 0;
  for (const RingNode& n : ring_nodes_)
    if (m.ring_count < PipelineStatusMsg::kMaxRings)
      m.rings[m.ring_count++] = n.stat(n.name, n.ring);
  m.counter_count = std::min(board_.size(), PipelineStatusMsg::kMaxCounters);
  for (int i = 0; i < m.counter_count; ++i) m.counters[i] = {board_.name(i), board_.value(i)};
  for (auto& f : status_feeds_) {
    f->buffer() = m;
    f->publish();
  }
  return m;
}

Stage* Pipeline::find_stage(const std::string& name) {
  for (const StageNode& n : nodes_)
    if (name == n.stage->name()) return n.stage;
  return nullptr;
}

bool Pipeline::finished() const noexcept {
  return hash_stage_->finished.load(std::memory_order_acquire);
}

void Pipeline::join() {
  // The pipeline's own stages first (they finish on their own), then the consumers.
  for (std::size_t i = 0; i < runners_.size(); ++i)
    if (nodes_[i].own) runners_[i]->join();
  for (std::size_t i = 0; i < runners_.size(); ++i)
    if (!nodes_[i].own) runners_[i]->join();
}

std::vector<std::string> Pipeline::thread_warnings() const {
  std::vector<std::string> w;
  for (const auto& r : runners_)
    if (r->started() && !r->applied().warning.empty())
      w.push_back(r->spec().name + ": " + r->applied().warning);
  return w;
}

Pipeline::FrameTotals Pipeline::frame_totals() const {
  FrameTotals t;
  t.in = grabber_->counters().in();
  t.used = hash_stage_->batches();
  t.dropped = grabber_->counters().total_drops() + synchronizer_->counters().total_drops() +
              echo_stage_->counters().total_drops();
  return t;
}

std::uint64_t Pipeline::frames_expected() const { return frames_->frame_count().value_or(0); }

void Pipeline::print_stats(std::FILE* f) const {
  std::fprintf(f, "%-15s %10s %10s %10s %10s %10s %10s\n", "stage", "in", "out", "dropped",
               "p50_us", "p99_us", "max_us");
  for (const Stage* s : stages()) {
    const StageCounters& c = s->counters();
    std::fprintf(f, "%-15s %10" PRIu64 " %10" PRIu64 " %10" PRIu64 " %10.1f %10.1f %10.1f\n",
                 c.name(), c.in(), c.out(), c.total_drops(), c.service.percentile_ns(0.5) / 1e3,
                 c.service.percentile_ns(0.99) / 1e3, c.service.max_ns() / 1e3);
    for (int i = 0; i < c.reason_count(); ++i)
      if (c.drops(i))
        std::fprintf(f, "    drop %-24s %10" PRIu64 "\n", c.reason_name(i), c.drops(i));
  }
  const LatencyHistogram& e = hash_stage_->end_to_end;
  std::fprintf(
      f,
      "end-to-end (frame+pose ready -> in hash): p50 %.1f us, p99 %.1f us, max %.1f us, n=%" PRIu64
      "\n",
      e.percentile_ns(0.5) / 1e3, e.percentile_ns(0.99) / 1e3, e.max_ns() / 1e3, e.count());
  std::fprintf(f, "voxels %zu (refused full %" PRIu64 "), rings high water:",
               hash_stage_->finished ? hash_->size() : 0,
               hash_stage_->finished ? hash_->refused_full() : 0);
  for (const RingNode& n : ring_nodes_) {
    const RingStatusRow r = n.stat(n.name, n.ring);
    std::fprintf(f, " %s %" PRIu64 "/%" PRIu64, r.name, r.high_water, r.capacity);
  }
  std::fprintf(f, "\n");
}

namespace {

void write_histogram(JsonWriter& j, const char* key, const LatencyHistogram& h) {
  j.begin_object(key);
  j.value("count", h.count());
  j.value("p50_ns", h.percentile_ns(0.5));
  j.value("p99_ns", h.percentile_ns(0.99));
  j.value("max_ns", h.max_ns());
  j.value("mean_ns", h.mean_ns());
  j.end_object();
}

// summary.json "calib_health" (docs/file-formats.md): the live figure at the end of the run.
void write_calib_health(JsonWriter& j, const CalibHealthStage* stage, const CalibHealthParams& p) {
  j.begin_object("calib_health");
  j.value("enabled", stage != nullptr);
  if (stage) {
    const CalibHealthFigure fig = stage->figure();
    const CalibHealthFigure* f = &fig;
    j.value("state", calib_health_state_name(f->state));
    if (f->state == CalibHealthState::kUnknown) j.value("reason", std::string(f->reason));
    j.value("residual_mm", f->residual_mm);
    j.value("baseline_mm", f->baseline_mm);
    j.value("baseline_from", std::string(p.baseline_mm > 0 ? "config" : "first passes"));
    j.value("ratio", f->ratio);
    j.value("drift_ratio", p.drift_ratio);
    j.value("thickness_mm", f->thickness_mm);
    j.value("passes", f->passes);
    j.value("passes_compared", static_cast<std::uint64_t>(f->passes_compared));
    j.value("cells_compared", static_cast<std::uint64_t>(f->cells_compared));
    j.value("cells_not_one_surface", static_cast<std::uint64_t>(f->cells_thick));
    j.value("evaluations", f->evaluations);
    j.value("passes_not_compared", f->passes_not_compared);
    j.value("drift_evaluations", f->drift_evaluations);
    j.value("peak_ratio", f->peak_ratio);
    j.value("first_drift_capture_ns", static_cast<std::int64_t>(f->first_drift_capture_ns));
    j.value("points_used", f->points_used);
    j.value("points_bad", f->points_bad);
    j.value("points_outside_grid", f->points_outside);
    j.value("batches_missed", f->batches_missed);
    write_histogram(j, "service_latency", stage->counters().service);  // per frame
  }
  j.end_object();
}

}  // namespace

std::vector<Voxel> Pipeline::output_voxels(std::size_t* left_out,
                                           std::size_t* left_out_transient) const {
  // Straight from the final map (is_output, then the clusters): one copy, of what is kept.
  ClusterFilter clusters(hash_->output_size(), cluster_cue(config_.voxel.occupancy));
  const std::size_t n = clusters.apply_map(*hash_);
  std::vector<Voxel> out(n);
  for (std::size_t i = 0; i < n; ++i) out[i] = hash_->stored(clusters.kept()[i]);
  if (left_out) *left_out = clusters.left_out() - clusters.left_out_transient();
  if (left_out_transient) *left_out_transient = clusters.left_out_transient();
  return out;
}

std::string Pipeline::summary_json(double wall_s, const std::string& config_path) const {
  JsonWriter j;
  j.begin_object();
  j.value("schema", "echosight.summary/1");
  j.value("config", config_path.empty() ? std::string("<built-in defaults>") : config_path);
  j.value("frame_source", frames_->name());
  j.value("pose_source", poses_->name());
  j.value("wall_time_s", wall_s);
  j.value("stopped_early", stop_.load());

  const FrameTotals t = frame_totals();
  j.begin_object("frames");
  j.value("in", t.in);
  j.value("used", t.used);
  j.value("dropped_total", t.dropped);
  j.value("source_gaps", grabber_->source_gaps());
  j.begin_object("dropped");
  for (const Stage* s :
       {static_cast<const Stage*>(grabber_.get()), static_cast<const Stage*>(synchronizer_.get()),
        static_cast<const Stage*>(echo_stage_.get())}) {
    const StageCounters& c = s->counters();
    for (int i = 0; i < c.reason_count(); ++i) j.value(c.reason_name(i), c.drops(i));
  }
  j.end_object();
  j.value("in_flight", t.in - t.used - t.dropped);
  j.begin_object("source_counters");
  for (const auto& [name, value] : frames_->source_counters()) j.value(name.c_str(), value);
  j.end_object();
  if (const std::string why = frames_->end_reason(); !why.empty()) j.value("end_reason", why);
  j.end_object();

  const StageCounters& pc = pose_reader_->counters();
  j.begin_object("poses");
  j.value("in", pc.in());
  j.value("accepted", pc.out());
  j.value("rejected_total", pc.total_drops());
  j.begin_object("rejected");
  for (int i = 0; i < pc.reason_count(); ++i) j.value(pc.reason_name(i), pc.drops(i));
  j.end_object();
  j.begin_object("source_counters");
  for (const auto& [name, value] : poses_->source_counters()) j.value(name.c_str(), value);
  j.end_object();
  if (const std::string why = poses_->end_reason(); !why.empty()) j.value("end_reason", why);
  j.end_object();

  j.value("points", hash_stage_->points_inserted());
  j.begin_object("voxels");
  // count: what cloud.ply holds; above_threshold: the map's output before the cluster cue;
  // stored: every voxel the map holds, output or not.
  std::size_t small_clusters = 0, transient_clusters = 0;
  const std::size_t written = output_voxels(&small_clusters, &transient_clusters).size();
  j.value("count", static_cast<std::uint64_t>(written));
  j.value("above_threshold", static_cast<std::uint64_t>(hash_->output_size()));
  j.value("in_small_clusters", static_cast<std::uint64_t>(small_clusters));
  j.value("in_transient_clusters", static_cast<std::uint64_t>(transient_clusters));
  j.value("stored", static_cast<std::uint64_t>(hash_->size()));
  j.value("created", static_cast<std::uint64_t>(hash_->size()));
  j.value("confirmed", hash_->confirmed());
  j.value("faded", hash_->faded());
  j.value("size_m", hash_->voxel_size());
  j.value("capacity", static_cast<std::uint64_t>(hash_->capacity()));
  j.value("max_voxels", static_cast<std::uint64_t>(hash_->max_voxels()));
  j.value("points_refused_full", hash_->refused_full());
  j.value("points_out_of_range", hash_->out_of_range());
  j.end_object();

  j.begin_object("echo_cues");
  j.value("look_past_grey", config_.echo.look_past_grey);
  j.value("looked_past", echo_stage_->looked_past());
  j.end_object();

  const CarveCounts cc = hash_stage_->carve_counts();
  j.begin_object("carving");
  j.value("enabled", config_.voxel.occupancy.enabled);
  j.value("rays", cc.rays);
  j.value("rays_non_finite", cc.rays_non_finite);
  j.value("rays_clipped", cc.rays_clipped);
  j.value("voxels_visited", cc.voxels_visited);
  j.value("voxel_updates", cc.voxel_updates);
  j.value("voxels_grazed", cc.voxels_grazed);
  write_histogram(j, "carve_time", hash_stage_->carve_time);
  j.end_object();

  j.begin_object("stages");
  for (const Stage* s : stages()) {
    const StageCounters& c = s->counters();
    j.begin_object(c.name());
    j.value("in", c.in());
    j.value("out", c.out());
    j.begin_object("drops");
    for (int i = 0; i < c.reason_count(); ++i) j.value(c.reason_name(i), c.drops(i));
    j.end_object();
    write_histogram(j, "service_latency", c.service);
    j.end_object();
  }
  j.end_object();

  j.begin_object("rings");
  for (const RingNode& n : ring_nodes_) {
    const RingStatusRow r = n.stat(n.name, n.ring);
    j.begin_object(r.name);
    j.value("capacity", r.capacity);
    j.value("high_water", r.high_water);
    j.end_object();
  }
  j.end_object();

  write_histogram(j, "end_to_end_latency", hash_stage_->end_to_end);

  j.begin_array("threads");
  for (const auto& r : runners_) {
    j.begin_object();
    j.value("stage", r->stage()->name());
    j.value("name", r->spec().name);
    j.value("core", r->spec().core);
    j.value("pinned", r->applied().pinned);
    j.value("realtime", r->applied().realtime);
    j.value("priority", r->spec().priority);
    j.value("nice", r->spec().nice);
    j.end_object();
  }
  j.end_array();
  write_calib_health(j, health_.get(), config_.calib_health);
  for (const auto& [key, json] : summary_sections_) j.raw(key.c_str(), json());
  j.end_object();
  return j.str();
}

}  // namespace echosight

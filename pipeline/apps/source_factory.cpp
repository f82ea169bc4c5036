#include "pipeline/apps/source_factory.h"

#include <sys/stat.h>

#include <stdexcept>

#include "firmware_bridge/host/can_pose_source.h"
#include "firmware_bridge/host/candump_pose_source.h"
#include "firmware_bridge/host/pulse_matched_frame_source.h"
#include "firmware_bridge/host/triggered_frame_source.h"
#include "pipeline/sim/sim_sources.h"
#include "pipeline/sources/csv_pose_source.h"
#include "pipeline/sources/image_folder_source.h"
#include "pipeline/sources/mcap_sources.h"
#include "pipeline/sources/mha_frame_source.h"
#include "pipeline/sources/mha_pair.h"
#include "pipeline/sources/mha_pose_source.h"
#include "pipeline/sources/rtde/rtde_pose_source.h"
#include "pipeline/sources/video_capture_source.h"
#include "pipeline/sources/y4m_pipe_source.h"

namespace echosight {

namespace {

// Simulated frames on a live robot's timeline: the RTDE robot simulator's controller clock is
// the scan clock (controller time t = scan time t), so frame k is stamped with the host time of
// controller time frame_time(k) instead of the pipeline's replay shift. See docs/ur-rtde.md.
class RobotTimelineFrameSource final : public FrameSource {
 public:
  RobotTimelineFrameSource(std::unique_ptr<FrameSource> inner, TimeNs controller_zero_host_ns)
      : inner_(std::move(inner)) {
    inner_->set_time_shift(controller_zero_host_ns);
  }
  const char* name() const override { return inner_->name(); }
  int width() const override { return inner_->width(); }
  int height() const override { return inner_->height(); }
  bool is_live() const override { return inner_->is_live(); }
  std::optional<TimeNs> first_timestamp_ns() const override { return std::nullopt; }
  void set_time_shift(TimeNs) override {}  // the robot's clock sets the timeline
  std::optional<std::uint64_t> frame_count() const override { return inner_->frame_count(); }
  ReadResult read(std::uint8_t* dst, FrameInfo* info) noexcept override {
    return inner_->read(dst, info);
  }

 private:
  std::unique_ptr<FrameSource> inner_;
};

// A FIFO carries a live stream: YUV4MPEG2 through the own reader (no allocation per frame)
// unless frames.stream_decoder asks for FFmpeg; devices and files go through OpenCV.
std::unique_ptr<FrameSource> make_video_source(const Config& c, int w, int h) {
  struct stat st {};
  if (c.frames.stream_decoder == "y4m" && ::stat(c.frames.path.c_str(), &st) == 0 &&
      S_ISFIFO(st.st_mode))
    return std::make_unique<Y4mPipeSource>(c.frames.path, w, h, c.frames.stream_reconnect_s);
  return std::make_unique<VideoCaptureSource>(c.frames.path, w, h, c.frames.stream_reconnect_s);
}

std::unique_ptr<RtdePoseSource> make_rtde(const Config& c) {
  auto src = std::make_unique<RtdePoseSource>(c.poses.rtde);
  src->connect();  // a wrong address or a refused recipe fails here, with its reason
  return src;
}

std::unique_ptr<can::CanPoseSource> make_can(const Config& c) {
  can::CanPoseOptions o;
  const std::string& p = c.poses.path;
  if (p.rfind("fd:", 0) == 0) {
    try {
      o.fd = std::stoi(p.substr(3));
    } catch (const std::exception&) {
      throw std::runtime_error("poses.path \"" + p + "\": fd:N needs a descriptor number");
    }
  } else {
    o.interface = p;
  }
  o.stall_timeout_s = c.poses.can_stall_timeout_s;
  o.expect_bitrate = static_cast<std::uint32_t>(c.poses.can_bitrate);
  o.expect_data_bitrate = static_cast<std::uint32_t>(c.poses.can_data_bitrate);
  return std::make_unique<can::CanPoseSource>(o);
}

}  // namespace

Sources make_sources(const Config& c) {
  Sources s;
  const int w = c.fan.image_width, h = c.fan.image_height;
  if (c.frames.source == "sim" && c.poses.source == "rtde") {
    s.simulation = Simulation::create(sim_config_for(c));  // frames only: poses come from the robot
    auto rtde = make_rtde(c);
    // The first packages fix the controller -> host mapping; read() replays them.
    if (!rtde->wait_for_clock(64, 3.0))
      throw std::runtime_error("poses " + rtde->address() + ": no data packages within 3 s");
    TimeNs zero = 0;
    rtde->controller_to_host_ns(0.0, &zero);
    s.frames = std::make_unique<RobotTimelineFrameSource>(
        std::make_unique<SimFrameSource>(s.simulation), zero);
    s.poses = std::move(rtde);
    return s;
  }
  if (c.frames.source == "sim" && (c.poses.source == "can" || c.poses.source == "candump")) {
    // Simulated frames timed by the bridge's frame-sync pulses (docs/can-protocol.md).
    s.simulation = Simulation::create(sim_config_for(c));
    auto frames = std::make_unique<SimFrameSource>(s.simulation);
    const double fps = s.simulation->config().fps;
    if (c.poses.source == "can") {
      auto src = make_can(c);
      if (!src->wait_for_clock(16, true, c.poses.can_startup_timeout_s))
        throw std::runtime_error("poses can:" + src->address() +
                                 ": no time sync and frame-sync pulse from the bridge within " +
                                 std::to_string(c.poses.can_startup_timeout_s) + " s");
      s.frames = std::make_unique<can::TriggeredFrameSource>(std::move(frames), src->triggers(),
                                                             fps, true, c.poses.can_trigger_wait_s);
      s.poses = std::move(src);
    } else {
      auto src = std::make_unique<can::CandumpPoseSource>(c.poses.path);
      if (src->size() == 0)
        throw std::runtime_error(
            "poses candump:" + c.poses.path + ": no bridge poses in the log" +
            (src->first_error().empty() ? "" : " (" + src->first_error() + ")"));
      s.frames = std::make_unique<can::TriggeredFrameSource>(
          std::move(frames), src->triggers(), fps, false, c.poses.can_trigger_wait_s);
      s.poses = std::move(src);
    }
    return s;
  }
  if (c.frames.source == "sim") {
    s.simulation = Simulation::create(sim_config_for(c));
    s.frames = std::make_unique<SimFrameSource>(s.simulation);
    s.poses = std::make_unique<SimPoseSource>(s.simulation);
    return s;
  }
  if (c.frames.source == "video" && c.poses.source == "can") {
    // The bridge first, so its clock is settled before the first frame is stamped; then the
    // capture. A live capture's frames are timed by the frame-sync pulses they arrive after.
    auto src = make_can(c);
    if (!src->wait_for_clock(16, false, c.poses.can_startup_timeout_s))
      throw std::runtime_error("poses can:" + src->address() +
                               ": no time sync from the bridge within " +
                               std::to_string(c.poses.can_startup_timeout_s) + " s");
    s.frames = make_video_source(c, w, h);
    if (s.frames->is_live())
      s.frames = std::make_unique<can::PulseMatchedFrameSource>(
          std::move(s.frames), src->triggers(), c.poses.can_capture_latency_s);
    s.poses = std::move(src);
    return s;
  }
  if (c.frames.source == "mha" && c.poses.source == "mha" && c.frames.path != c.poses.path) {
    // PLUS's two-file form: a video buffer and a tracker buffer on one clock, checked as a
    // pair (a swapped pair or two unrelated recordings fail here, naming the file).
    MhaPoseOptions o;
    o.tool = c.poses.mha_tool;
    o.reference = c.poses.mha_reference;
    MhaSequence video(c.frames.path), tracker(c.poses.path);
    check_mha_pair(video, tracker, o);
    s.poses = std::make_unique<MhaPoseSource>(tracker, o);
    s.frames = std::make_unique<MhaFrameSource>(std::move(video));
    return s;
  }
  if (c.frames.source == "mha")
    s.frames = std::make_unique<MhaFrameSource>(c.frames.path);
  else if (c.frames.source == "folder")
    s.frames = std::make_unique<ImageFolderSource>(c.frames.path, w, h);
  else if (c.frames.source == "video")
    s.frames = make_video_source(c, w, h);
  else if (c.frames.source == "mcap")
    s.frames = std::make_unique<McapFrameSource>(c.frames.path, w, h);
  else
    throw std::runtime_error("frames.source: unknown source \"" + c.frames.source + "\"");

  if (c.poses.source == "csv") {
    s.poses = std::make_unique<CsvPoseSource>(c.poses.path);
  } else if (c.poses.source == "mha") {
    MhaPoseOptions o;
    o.tool = c.poses.mha_tool;
    o.reference = c.poses.mha_reference;
    s.poses = std::make_unique<MhaPoseSource>(c.poses.path, o);
  } else if (c.poses.source == "rtde") {
    s.poses = make_rtde(c);
  } else if (c.poses.source == "can") {
    s.poses = make_can(c);
  } else if (c.poses.source == "candump") {
    s.poses = std::make_unique<can::CandumpPoseSource>(c.poses.path);
  } else if (c.poses.source == "mcap") {
    s.poses = std::make_unique<McapPoseSource>(c.poses.path);
  } else {
    throw std::runtime_error("poses.source: unknown source \"" + c.poses.source + "\"");
  }
  return s;
}

}  // namespace echosight

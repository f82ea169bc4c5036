// echosight-headset: the glasses-side reference subscriber (docs/dds.md). Subscribes to the
// daemon's topics, keeps the scene and the inference results (labelled region, object of
// interest, completed object), renders the augmented view from the viewer's pose (PNGs, and with
// --window an interactive view) and reports the latency from capture to receipt.
// Contract: `echosight-headset --out DIR --duration S` writes DIR/scene.ply, DIR/completed.ply,
// DIR/view_*.png and DIR/latency.json (formats: docs/file-formats.md).
#include <signal.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "pipeline/cli/cli_app.h"
#include "pipeline/dds/dds_security.h"
#include "pipeline/dds/topics.h"
#include "pipeline/dds/wall_clock.h"
#include "pipeline/headset/frame_trace_join.h"
#include "pipeline/headset/headset_render.h"
#include "pipeline/headset/headset_samples.h"
#include "pipeline/headset/headset_scene.h"
#include "pipeline/headset/latency_stats.h"
#include "pipeline/headset/view_controls.h"
#include "pipeline/headset/view_layers.h"
#include "pipeline/imageio/opencv_io.h"

#ifdef ECHOSIGHT_HEADSET_WINDOW
#include <opencv2/highgui.hpp>
#endif

using namespace echosight;
using namespace echosight::dds;
using namespace echosight::headset;

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop.store(true); }

// "x,y,z,qx,qy,qz,qw" -> camera_to_base.
bool parse_pose(const std::string& s, Eigen::Isometry3d* out) {
  std::stringstream ss(s);
  double v[7];
  char comma;
  for (int i = 0; i < 7; ++i) {
    if (!(ss >> v[i])) return false;
    if (i < 6 && !(ss >> comma && comma == ',')) return false;
  }
  const Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);
  if (q.norm() < 1e-9) return false;
  *out = Eigen::Isometry3d::Identity();
  out->linear() = q.normalized().toRotationMatrix();
  out->translation() = Eigen::Vector3d(v[0], v[1], v[2]);
  return true;
}

#ifdef ECHOSIGHT_HEADSET_WINDOW
constexpr const char* kWindowName = "echosight-headset";

// highgui's mouse callback (called from inside waitKey, on the main thread) -> ViewControls.
void on_mouse(int event, int x, int y, int flags, void* user) {
  auto* c = static_cast<ViewControls*>(user);
  const bool shift = (flags & cv::EVENT_FLAG_SHIFTKEY) != 0;
  switch (event) {
    case cv::EVENT_LBUTTONDOWN:
      c->press(MouseButton::kLeft, x, y, shift);
      break;
    case cv::EVENT_MBUTTONDOWN:
      c->press(MouseButton::kMiddle, x, y, shift);
      break;
    case cv::EVENT_RBUTTONDOWN:
      c->press(MouseButton::kRight, x, y, shift);
      break;
    case cv::EVENT_MOUSEMOVE:
      c->move(x, y);
      break;
    case cv::EVENT_LBUTTONUP:
    case cv::EVENT_MBUTTONUP:
    case cv::EVENT_RBUTTONUP:
      c->release();
      break;
    case cv::EVENT_MOUSEWHEEL:
      c->wheel(cv::getMouseWheelDelta(flags));
      break;
    default:
      break;
  }
}
#endif

// Latency in ms of a sample stamped `stamp` (wall clock, the capture time) received now.
double ms_since(const builtin_interfaces_msg_dds__Time_& stamp) {
  return static_cast<double>(realtime_ns() - from_ros_time(stamp)) / 1e6;
}

}  // namespace

int main(int argc, char** argv) {
  cli::App app{
      "echosight-headset: glasses-side reference subscriber. Receives the scene, per-frame points "
      "and probe pose\n"
      "from echosightd over DDS, renders the view from the viewer's pose to PNG (or a window), "
      "writes the scene\n"
      "as PLY and the capture-to-receive latency as JSON. Cyclone reads its network profile from "
      "CYCLONEDDS_URI\n"
      "(pipeline/dds/profiles/). Docs: docs/dds.md."};
  std::string out_dir = "headset-out", viewer_pose_arg, colour_arg = "auto", security_dir,
              identity = "headset", layers_arg = "all";
  double duration = 10, png_period = 1.0, fov = 60, overhead_m = 0.35;
  int domain = 0, width = 640, height = 480;
  bool window = false, hide_probe = false;
  app.add_option("--out", out_dir, "folder for scene.ply, view_*.png, latency.json (created)")
      ->capture_default_str();
  app.add_option("--duration", duration, "seconds to run (SIGINT/SIGTERM end it early)")
      ->check(cli::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--domain", domain, "DDS domain id")
      ->check(cli::Range(0, 232))
      ->capture_default_str();
  app.add_option("--viewer-pose", viewer_pose_arg,
                 "x,y,z,qx,qy,qz,qw: camera-to-base pose of the viewer, optical convention (z "
                 "forward, y down); "
                 "a PoseStamped on rt/echosight/viewer_pose overrides it. Default: looking down "
                 "from above the scene");
  app.add_option("--overhead-height", overhead_m, "default viewer: metres above the scene centre")
      ->capture_default_str();
  app.add_option("--width", width, "image width, pixels")
      ->check(cli::Range(16, 8192))
      ->capture_default_str();
  app.add_option("--height", height, "image height, pixels")
      ->check(cli::Range(16, 8192))
      ->capture_default_str();
  app.add_option("--fov", fov, "horizontal field of view, degrees")
      ->check(cli::Range(1.0, 170.0))
      ->capture_default_str();
  app.add_option("--png-period", png_period,
                 "seconds between view_NNNN.png frames (0: only the final one)")
      ->check(cli::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--colour", colour_arg,
                 "auto (label when labelled, else intensity) | intensity | label")
      ->check(cli::IsMember({"auto", "intensity", "label"}))
      ->capture_default_str();
  app.add_flag("--hide-probe", hide_probe, "do not draw the probe (as --layers without probe)");
  app.add_option("--layers", layers_arg,
                 "layers drawn: all, none or a comma list of scene,frames,segmentation,object,"
                 "completion,legend,probe (the window's keys toggle them)")
      ->capture_default_str();
  app.add_flag("--window", window,
               "also show an interactive view in a window (needs a display: DISPLAY): drag to "
               "orbit, shift/middle drag to pan, right drag or wheel to zoom, keys s f g o c l p "
               "toggle the layers, r resets, q quits");
  app.add_option("--security", security_dir,
                 "DDS Security: folder made by scripts/dds-security-setup");
  app.add_option("--identity", identity, "DDS Security identity in that folder")
      ->capture_default_str();
  std::string status_log_path, latency_log_path, trace_log_path;
  double slow_ms = 0;
  app.add_option("--latency-log", latency_log_path,
                 "write each frame batch's receive time, capture stamp (wall clock ns) and point "
                 "count to FILE (CSV: t_receive_ns,t_capture_ns,points)");
  app.add_option("--status-log", status_log_path,
                 "append every rt/echosight/status sample to FILE as one JSON line (JSON Lines; "
                 "docs/dds.md)");
  app.add_option("--trace-log", trace_log_path,
                 "write each frame's stage stamps (rt/echosight/frame_trace, needs the daemon's "
                 "dds.frame_trace = true) joined with this headset's receipt of its batch to FILE "
                 "(CSV, CLOCK_MONOTONIC ns: frame_seq,capture_ns,grabbed_ns,synced_ns,echoed_ns,"
                 "projected_ns,hashed_ns,write_ns,received_ns,points; docs/dds.md)");
  app.add_option("--slow-ms", slow_ms,
                 "act as a slow subscriber: spend this many milliseconds on every frame batch "
                 "taken (the soak's slow-subscriber fault)")
      ->check(cli::Range(0.0, 10000.0))
      ->capture_default_str();
  ECHOSIGHT_CLI_PARSE(app, argc, argv);

  std::optional<Eigen::Isometry3d> viewer_cli;
  if (!viewer_pose_arg.empty()) {
    Eigen::Isometry3d t;
    if (!parse_pose(viewer_pose_arg, &t)) {
      std::fprintf(
          stderr,
          "echosight-headset: --viewer-pose: expected 7 numbers x,y,z,qx,qy,qz,qw, got '%s'\n",
          viewer_pose_arg.c_str());
      return 2;
    }
    viewer_cli = t;
  }
  const ColourBy colour = colour_arg == "label"       ? ColourBy::kLabel
                          : colour_arg == "intensity" ? ColourBy::kIntensity
                                                      : ColourBy::kAuto;
  Layers layers;
  {
    std::string error;
    if (!parse_layers(layers_arg, &layers, &error)) {
      std::fprintf(stderr, "echosight-headset: --layers: %s\n", error.c_str());
      return 2;
    }
    if (hide_probe) layers.set(Layer::kProbe, false);
  }
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) {
    std::fprintf(stderr, "echosight-headset: --out %s: %s\n", out_dir.c_str(),
                 ec.message().c_str());
    return 2;
  }
  std::FILE* status_log = nullptr;
  if (!status_log_path.empty() && !(status_log = std::fopen(status_log_path.c_str(), "a"))) {
    std::fprintf(stderr, "echosight-headset: --status-log %s: cannot write\n",
                 status_log_path.c_str());
    return 2;
  }
  std::FILE* latency_log = nullptr;
  if (!latency_log_path.empty()) {
    if (!(latency_log = std::fopen(latency_log_path.c_str(), "w"))) {
      std::fprintf(stderr, "echosight-headset: --latency-log %s: cannot write\n",
                   latency_log_path.c_str());
      return 2;
    }
    std::fprintf(latency_log, "t_receive_ns,t_capture_ns,points\n");
  }
  std::FILE* trace_log = nullptr;
  if (!trace_log_path.empty()) {
    if (!(trace_log = std::fopen(trace_log_path.c_str(), "w"))) {
      std::fprintf(stderr, "echosight-headset: --trace-log %s: cannot write\n",
                   trace_log_path.c_str());
      return 2;
    }
    std::fprintf(trace_log,
                 "frame_seq,capture_ns,grabbed_ns,synced_ns,echoed_ns,projected_ns,hashed_ns,"
                 "write_ns,received_ns,points\n");
  }
  signal(SIGINT, on_signal);
  signal(SIGTERM, on_signal);
  // Batch stamps are wall time; the trace is CLOCK_MONOTONIC (frame_trace_join.h).
  const TimeNs wall_minus_monotonic = realtime_ns() - monotonic_ns();
  FrameTraceJoin join;
  LatencyStats leg_latency[kLegCount];
  auto drain_joined = [&] {
    for (const JoinedFrame& f : join.take_joined()) {
      TimeNs legs[kLegCount];
      leg_durations(f, legs);
      for (int i = 0; i < kLegCount; ++i) leg_latency[i].add(static_cast<double>(legs[i]) / 1e6);
      if (trace_log) {
        const TraceStamps& t = f.trace;
        std::fprintf(trace_log, "%llu,%lld,%lld,%lld,%lld,%lld,%lld,%lld,%lld,%u\n",
                     static_cast<unsigned long long>(t.frame_seq),
                     static_cast<long long>(t.capture_ns), static_cast<long long>(t.grabbed_ns),
                     static_cast<long long>(t.synced_ns), static_cast<long long>(t.echoed_ns),
                     static_cast<long long>(t.projected_ns), static_cast<long long>(t.hashed_ns),
                     static_cast<long long>(t.write_ns), static_cast<long long>(f.received_ns),
                     t.points);
      }
    }
  };

  HeadsetScene scene;
  LatencyStats frame_latency, scene_latency, pose_latency;
  // Capture -> receipt of the inference results: the labelled region (capture -> labelled
  // object on the headset), the object of interest, and the completed object.
  LatencyStats segmentation_latency, detected_latency, completed_latency;
  std::uint64_t statuses = 0, status_frames_in = 0, status_batches_published = 0, poses = 0;
  std::string health_state;  // the last calib_health.state seen
  std::optional<Eigen::Isometry3d> viewer_topic;
  int png_index = 0;
  try {
    Participant participant;
    if (security_dir.empty()) {
      participant = Participant(static_cast<dds_domainid_t>(domain));
    } else {
      const Qos q = secure_participant_qos(security_dir, identity);
      participant = Participant(static_cast<dds_domainid_t>(domain), &q);
    }
    Topic frame_t(participant, &sensor_msgs_msg_dds__PointCloud2__desc, kFramePointsTopic);
    Topic scene_t(participant, &sensor_msgs_msg_dds__PointCloud2__desc, kSceneTopic);
    Topic pose_t(participant, &geometry_msgs_msg_dds__PoseStamped__desc, kProbePoseTopic);
    Topic viewer_t(participant, &geometry_msgs_msg_dds__PoseStamped__desc, kViewerPoseTopic);
    Topic status_t(participant, &echosight_msg_dds__PipelineStatus__desc, kStatusTopic);
    Topic trace_t(participant, &echosight_msg_dds__FrameTrace__desc, kFrameTraceTopic);
    Topic seg_t(participant, &sensor_msgs_msg_dds__PointCloud2__desc, kSegmentationTopic);
    Topic detected_t(participant, &echosight_msg_dds__DetectedObjects__desc, kDetectedObjectsTopic);
    Topic completed_t(participant, &echosight_msg_dds__CompletedObjects__desc,
                      kCompletedObjectsTopic);
    // Reader history deep enough for a second of frames at 240 frames/s between takes.
    Reader<sensor_msgs_msg_dds__PointCloud2_> frames(participant, frame_t, frame_points_qos(256));
    Reader<sensor_msgs_msg_dds__PointCloud2_> scenes(participant, scene_t, scene_qos());
    Reader<geometry_msgs_msg_dds__PoseStamped_> probe(participant, pose_t, pose_qos());
    Reader<geometry_msgs_msg_dds__PoseStamped_> viewer(participant, viewer_t, pose_qos());
    Reader<echosight_msg_dds__PipelineStatus_> status(participant, status_t, status_qos());
    Reader<echosight_msg_dds__FrameTrace_> traces(participant, trace_t, frame_points_qos(256));
    // The newest result matters (and a late joiner gets it): rt/echosight/completed_object,
    // the same cloud for ROS 2 tools, is not read.
    Reader<sensor_msgs_msg_dds__PointCloud2_> segmentations(participant, seg_t, results_qos());
    Reader<echosight_msg_dds__DetectedObjects_> detections(participant, detected_t, results_qos());
    Reader<echosight_msg_dds__CompletedObjects_> completions(participant, completed_t,
                                                             results_qos());
    WaitSet ws(participant);
    for (const Entity* r :
         {static_cast<const Entity*>(&frames), static_cast<const Entity*>(&scenes),
          static_cast<const Entity*>(&probe), static_cast<const Entity*>(&viewer),
          static_cast<const Entity*>(&status), static_cast<const Entity*>(&traces),
          static_cast<const Entity*>(&segmentations), static_cast<const Entity*>(&detections),
          static_cast<const Entity*>(&completions)})
      ws.attach_data_available(*r);

    // The --out view: the viewer's pose, else overhead the scene's centre. *orbit_m: the
    // distance from the camera to the point the window orbits about.
    auto default_camera = [&](double* orbit_m) {
      Camera cam;
      if (viewer_topic || viewer_cli) {
        cam.camera_to_base = viewer_topic ? *viewer_topic : *viewer_cli;
        cam.width = width;
        cam.height = height;
        cam.fov_deg = fov;
        // About the scene's centre as seen along the view axis, when it is ahead.
        const double ahead = (scene.centre() - cam.camera_to_base.translation())
                                 .dot(cam.camera_to_base.linear().col(2));
        *orbit_m = ahead > OrbitCamera::kMinDistance ? ahead : overhead_m;
      } else {
        cam = overhead_camera(scene.centre(), overhead_m, width, height, fov);
        *orbit_m = overhead_m;
      }
      return cam;
    };
    const RenderOptions png_options{colour, layers, ""};
    auto render = [&](const char* name) {
      double orbit_m;
      const cv::Mat img = render_view(scene, default_camera(&orbit_m), png_options);
      const std::string path = out_dir + "/" + name;
      if (!imageio::imwrite(path, img))
        std::fprintf(stderr, "echosight-headset: %s: write failed\n", path.c_str());
    };

    // The interactive window: shown from this thread between takes (waitKey(1) pumps its
    // events, the mouse callback runs inside it), so the DDS loop never blocks on it.
    bool show = false;
    Camera view_cam;
    view_cam.width = width;
    view_cam.height = height;
    view_cam.fov_deg = fov;
    ViewControls controls(layers, view_cam.focal_px());
    if (window) {
#ifdef ECHOSIGHT_HEADSET_WINDOW
      const char* display = std::getenv("DISPLAY");
      const char* wayland = std::getenv("WAYLAND_DISPLAY");
      // Without a display highgui aborts the process: check first, carry on with PNGs.
      if ((display && *display) || (wayland && *wayland)) {
        cv::namedWindow(kWindowName, cv::WINDOW_AUTOSIZE | cv::WINDOW_GUI_NORMAL);
        cv::setMouseCallback(kWindowName, on_mouse, &controls);
        show = true;
        std::fprintf(stderr, "echosight-headset: window: %s\n", ViewControls::help().c_str());
      } else {
        std::fprintf(stderr,
                     "echosight-headset: --window: no display (DISPLAY unset); writing PNGs "
                     "only\n");
      }
#else
      std::fprintf(
          stderr, "echosight-headset: --window: built without OpenCV highgui; writing PNGs only\n");
#endif
    }
    bool data_changed = true;
    TimeNs last_shown = 0;
    // Returns false when the window asks to end the run (q, Esc, or the window closed).
    auto pump_window = [&]() -> bool {
#ifdef ECHOSIGHT_HEADSET_WINDOW
      if (!show) return true;
      if (!controls.touched() && data_changed) {
        // Until the user moves the view it follows the --out view (which moves with the
        // scene's centre and the viewer pose).
        double orbit_m = 0;
        const Camera home = default_camera(&orbit_m);  // sets orbit_m: not in the same call
        controls.camera().set_home(home.camera_to_base, orbit_m);
      }
      const TimeNs now = monotonic_ns();
      // At most ~30 redraws a second: rendering a large scene costs milliseconds.
      if ((controls.take_changed() || data_changed) && now - last_shown >= 33'000'000) {
        Camera cam = view_cam;
        cam.camera_to_base = controls.camera().camera_to_base();
        cv::imshow(kWindowName,
                   render_view(scene, cam, {colour, controls.layers(), ViewControls::help()}));
        last_shown = now;
        data_changed = false;
      }
      if (!controls.key(cv::waitKey(1))) return false;
      if (cv::getWindowProperty(kWindowName, cv::WND_PROP_VISIBLE) < 1) return false;
#else
      (void)data_changed, (void)last_shown;
#endif
      return true;
    };

    const TimeNs t_end = monotonic_ns() + ns_from_seconds(duration);
    TimeNs next_png = png_period > 0 ? monotonic_ns() + ns_from_seconds(png_period) : 0;
    while (!g_stop.load() && monotonic_ns() < t_end) {
      // Shorter with a window, so the mouse gets answered between samples.
      ws.wait(show ? DDS_MSECS(10) : DDS_MSECS(50));
      for (;;) {
        const int n = frames.take_each(
            [&](const sensor_msgs_msg_dds__PointCloud2_& c, const dds_sample_info_t&) {
              const TimeNs now_wall = realtime_ns(), stamp = from_ros_time(c.header.stamp);
              frame_latency.add(static_cast<double>(now_wall - stamp) / 1e6);
              if (latency_log)
                std::fprintf(latency_log, "%lld,%lld,%u\n", static_cast<long long>(now_wall),
                             static_cast<long long>(stamp), c.width);
              data_changed |= scene.on_frame(c);
              join.add_batch(stamp - wall_minus_monotonic, monotonic_ns());
              if (slow_ms > 0 && !g_stop.load())
                std::this_thread::sleep_for(
                    std::chrono::microseconds(static_cast<long long>(slow_ms * 1000)));
            });
        if (n <= 0 || g_stop.load()) break;
      }
      while (
          traces.take_each([&](const echosight_msg_dds__FrameTrace_& t, const dds_sample_info_t&) {
            join.add_trace({t.frame_seq, t.capture_ns, t.grabbed_ns, t.synced_ns, t.echoed_ns,
                            t.projected_ns, t.hashed_ns, t.write_ns, t.points});
          }) > 0) {
      }
      drain_joined();
      scenes.take_each([&](const sensor_msgs_msg_dds__PointCloud2_& c, const dds_sample_info_t&) {
        const double ms = ms_since(c.header.stamp);
        if (scene.on_scene(c)) scene_latency.add(ms), data_changed = true;
      });
      // Malformed results are counted by HeadsetScene and add no latency.
      segmentations.take_each(
          [&](const sensor_msgs_msg_dds__PointCloud2_& c, const dds_sample_info_t&) {
            const double ms = ms_since(c.header.stamp);
            if (scene.on_segmentation(c)) segmentation_latency.add(ms), data_changed = true;
          });
      detections.take_each(
          [&](const echosight_msg_dds__DetectedObjects_& d, const dds_sample_info_t&) {
            const double ms = ms_since(d.header.stamp);
            if (scene.on_detected(d)) detected_latency.add(ms), data_changed = true;
          });
      completions.take_each(
          [&](const echosight_msg_dds__CompletedObjects_& c, const dds_sample_info_t&) {
            const double ms = ms_since(c.header.stamp);
            if (scene.on_completed(c)) completed_latency.add(ms), data_changed = true;
          });
      probe.take_each([&](const geometry_msgs_msg_dds__PoseStamped_& p, const dds_sample_info_t&) {
        pose_latency.add(static_cast<double>(realtime_ns() - from_ros_time(p.header.stamp)) / 1e6);
        scene.on_probe_pose(pose_from(p.pose));
        ++poses;
        data_changed = true;
      });
      viewer.take_each([&](const geometry_msgs_msg_dds__PoseStamped_& p, const dds_sample_info_t&) {
        viewer_topic = pose_from(p.pose);
        data_changed = true;
      });
      status.take_each([&](const echosight_msg_dds__PipelineStatus_& s, const dds_sample_info_t&) {
        ++statuses;
        status_frames_in = s.frames_in;
        status_batches_published = s.batches_published;
        if (status_log) write_status_line(status_log, s);
        // The live calibration figure: one line when the rig's state changes (a knocked probe
        // holder shows here while the cloud just blurs).
        const char* hs = s.calib_health.state ? s.calib_health.state : "";
        if (s.calib_health.enabled && health_state != hs) {
          health_state = hs;
          std::fprintf(stderr,
                       "echosight-headset: calibration health %s (residual %.2f mm, baseline "
                       "%.2f mm, ratio %.2f, %llu passes)%s%s\n",
                       hs, s.calib_health.residual_mm, s.calib_health.baseline_mm,
                       s.calib_health.ratio, static_cast<unsigned long long>(s.calib_health.passes),
                       s.calib_health.reason && *s.calib_health.reason ? ": " : "",
                       s.calib_health.reason ? s.calib_health.reason : "");
        }
      });
      if (next_png && monotonic_ns() >= next_png) {
        char name[32];
        std::snprintf(name, sizeof name, "view_%04d.png", png_index++);
        render(name);
        next_png += ns_from_seconds(png_period);
      }
      if (!pump_window()) break;
    }
    char name[32];
    std::snprintf(name, sizeof name, "view_%04d.png", png_index++);
    render(name);
    scene.write_ply(out_dir + "/scene.ply");
    scene.write_completed_ply(out_dir + "/completed.ply");
#ifdef ECHOSIGHT_HEADSET_WINDOW
    if (show) cv::destroyAllWindows();
#endif
  } catch (const std::exception& e) {
    std::fprintf(stderr, "echosight-headset: %s\n", e.what());
    return 1;
  }

  std::ofstream j(out_dir + "/latency.json");
  j << "{\n  \"schema\": \"echosight.headset_latency/1\",\n"
    << "  \"frame_points\": {\"received\": " << scene.frames()
    << ", \"points\": " << scene.frame_points() << ", \"out_of_order\": " << scene.out_of_order()
    << ", \"malformed\": " << scene.malformed_frames()
    << ", \"first_stamp_ns\": " << scene.first_frame_stamp()
    << ", \"last_stamp_ns\": " << scene.last_frame_stamp()
    << ", \"latency\": " << frame_latency.json() << "},\n"
    << "  \"scene\": {\"received\": " << scene.scenes() << ", \"points\": " << scene.scene_size()
    << ", \"malformed\": " << scene.malformed_scenes() << ", \"latency\": " << scene_latency.json()
    << "},\n"
    << "  \"probe_pose\": {\"received\": " << poses << ", \"latency\": " << pose_latency.json()
    << "},\n"
    << "  \"status\": {\"received\": " << statuses << ", \"last_frames_in\": " << status_frames_in
    << ", \"last_batches_published\": " << status_batches_published << "},\n"
    << "  \"frame_trace\": {\"joined\": " << join.joined()
    << ", \"batches_without_trace\": " << join.batches_without_trace()
    << ", \"traces_without_batch\": " << join.traces_without_batch()
    << ", \"unmatched_at_end\": " << join.pending() << ", \"legs\": {";
  for (int i = 0; i < kLegCount; ++i)
    j << (i ? ", " : "") << "\"" << kLegNames[i] << "\": " << leg_latency[i].json();
  j << "}},\n"
    << "  \"segmentation\": {\"received\": " << scene.segmentations()
    << ", \"points\": " << scene.segmentation_size()
    << ", \"malformed\": " << scene.malformed_segmentations()
    << ", \"latency\": " << segmentation_latency.json() << "},\n"
    << "  \"detected_objects\": {\"received\": " << scene.detections()
    << ", \"objects\": " << scene.objects().size()
    << ", \"malformed\": " << scene.malformed_detections()
    << ", \"latency\": " << detected_latency.json() << "},\n"
    << "  \"completed_objects\": {\"received\": " << scene.completions()
    << ", \"objects\": " << scene.completed_objects()
    << ", \"points\": " << scene.completed().size()
    << ", \"inferred\": " << scene.completed_inferred()
    << ", \"malformed\": " << scene.malformed_completions()
    << ", \"latency\": " << completed_latency.json() << "},\n"
    << "  \"views_written\": " << png_index << "\n}\n";
  if (!j) {
    std::fprintf(stderr, "echosight-headset: %s/latency.json: write failed\n", out_dir.c_str());
    return 1;
  }
  std::fprintf(stderr,
               "echosight-headset: %llu frames (%llu out of order), scene %zu points, latency p50 "
               "%.3f ms p99 %.3f "
               "ms max %.3f ms\n",
               static_cast<unsigned long long>(scene.frames()),
               static_cast<unsigned long long>(scene.out_of_order()), scene.scene_size(),
               frame_latency.percentile(0.5), frame_latency.percentile(0.99), frame_latency.max());
  return 0;
}

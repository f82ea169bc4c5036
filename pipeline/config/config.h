#pragma once
// Config: everything a run is made of: sources, rig geometry and calibration, stage settings,
// ring depths and the table of pinned threads. Every key is documented in docs/config.md.
// The built-in defaults describe the simulated tank scan, so an empty config file (or none)
// runs the simulator.
#include <Eigen/Geometry>
#include <map>
#include <string>
#include <vector>

#include "inference/worker/segmentation_worker_params.h"
#include "pipeline/dds/dds_params.h"
#include "pipeline/echo/echo_filter_params.h"
#include "pipeline/geometry/fan_geometry.h"
#include "pipeline/health/calib_health_params.h"
#include "pipeline/igtl/igtl_params.h"
#include "pipeline/output/output_params.h"
#include "pipeline/record/record_params.h"
#include "pipeline/runtime/thread_spec.h"
#include "pipeline/sim/sim_config.h"
#include "pipeline/sources/rtde/rtde_options.h"
#include "pipeline/stages/sync_params.h"
#include "pipeline/voxel/occupancy_params.h"

namespace echosight {

// The acquisition stages' threads, in pipeline order.
extern const std::vector<std::string> kStageThreadNames;
// Every thread the daemon starts, each a row of Config::threads and a [threads.<name>] table:
// the acquisition stages, then dds_publisher and segmentation (docs/config.md, [threads]).
extern const std::vector<std::string> kThreadNames;

struct Config {
  struct Run {
    bool realtime_playback = true;  // replays play at their recorded rate (false: --fast)
    double duration_s = 0;          // stop after this long; 0 = at the end of the source
    bool lock_memory = true;        // mlockall when permitted
    double heap_reserve_mib = 16;   // with lock_memory: free heap kept ahead for transient peaks
    bool progress = true;           // progress line on stderr
  } run;

  struct Frames {
    std::string source = "sim";          // sim | mha | folder | video
    std::string path;                    // .mha file, image folder, video file, FIFO or /dev/videoN
    double stream_reconnect_s = 2.0;     // video on a FIFO: wait this long for a writer
    std::string stream_decoder = "y4m";  // video on a FIFO: y4m (own reader) | ffmpeg (OpenCV)
  } frames;

  struct Poses {
    std::string source = "sim";  // sim | csv | mha | rtde | can | candump
    std::string path;  // pose CSV, .mha (mha: defaults to frames.path), rtde://HOST[:PORT],
                       // can: interface ("can0") or "fd:N"; candump: log file
    std::string mha_tool = "ProbeToTracker";
    std::string mha_reference = "ReferenceToTracker";  // "" = tool transform as is
    // rtde (docs/ur-rtde.md): the client's own options; host and port parsed from path.
    RtdeOptions rtde;
    // can / candump (docs/can-protocol.md).
    double can_stall_timeout_s = 1.0;    // no frame for this long: counted as a silence
    double can_trigger_wait_s = 0.2;     // how long a frame waits for its frame-sync pulse
    double can_startup_timeout_s = 3.0;  // clock samples and the first pulse must arrive by then
    double can_capture_latency_s = 0;    // live video: frame-sync pulse to frame arrival
    int can_bitrate = 0;       // can: the interface's nominal bit rate must be this (0: unchecked)
    int can_data_bitrate = 0;  // can: its CAN FD data-phase bit rate must be this (0: unchecked)
  } poses;

  FanGeometry fan;
  double mm_per_px[2] = {0.22, 0.22};  // pixel spacing x, y (derives ImageToProbe)
  Eigen::Affine3d image_to_probe;      // pixels -> probe, metres
  Eigen::Isometry3d probe_to_flange;   // hand-eye
  std::string image_to_probe_origin = "derived from fan and mm_per_px";

  SyncParams sync;
  EchoFilterParams echo;

  struct Voxel {
    double size_m = 0.001;
    long long capacity = 1 << 21;  // slots (power of two); max voxels = capacity * load factor
    double max_load_factor = 0.75;
    OccupancyParams occupancy;  // [voxel.occupancy]: the evidence map
  } voxel;

  struct Rings {
    int frames = 8;  // also the frame pool's slot count
    int poses = 1024;
    int synced = 8;
    int echoes = 16;
    int points = 16;
  } rings;

  std::map<std::string, ThreadSpec> threads;  // the thread table, by name (kThreadNames)
  // The row for `name`; throws std::out_of_range for a name not in kThreadNames.
  const ThreadSpec& thread(const std::string& name) const { return threads.at(name); }

  // DDS output to the glasses (dds/, docs/dds.md). Off in the built-in defaults so an offline
  // run needs no network; the installed service config turns it on.
  // The publisher's own settings are its params (dds/dds_params.h: domain_id, scene_rate_hz,
  // status_rate_hz, frame_points_history, tap_depth, frame_trace, security, security_dir,
  // security_identity); the application's two are here.
  struct Dds : dds::DdsPublisherParams {
    bool enabled = false;
    double match_wait_s = 0;  // at start-up, wait this long for a frame-points reader
  } dds;

  // The budgeted segmentation worker (inference/worker/, docs/config.md [inference]). Off by
  // default: it needs a weight file.
  // [inference]: the segmentation worker's own params (inference/worker/).
  using Inference = seg::SegmentationWorkerParams;
  Inference inference;
  // Checkpoints of the map to --out while running (pipeline/output/output_params.h).
  using Output = OutputParams;
  Output output;
  // The session recording (pipeline/record/record_params.h, docs/config.md [record]).
  RecordParams record;
  // The OpenIGTLink server for 3D Slicer (pipeline/igtl/igtl_params.h, docs/config.md [igtl]).
  IgtlParams igtl;
  // The live calibration health figure (pipeline/health/calib_health_params.h, docs/config.md
  // [calib_health], docs/calibration.md "Live health").
  CalibHealthParams calib_health;

  // Running under systemd (docs/operations.md).
  struct Service {
    double stall_timeout_s = 2.0;  // a stage with no step for this long withholds the watchdog ping
  } service;
  SimConfig sim;

  Config();  // the built-in defaults (the simulated tank scan)
  // Range along a beam, mm per pixel (for TGC and blanking).
  double range_mm_per_px() const;
};

struct ConfigResult {
  Config config;
  std::vector<std::string> errors;  // empty when valid
};

// Reads and validates a TOML file (or only the defaults when path is empty). Relative paths in
// the file are taken relative to the file's folder.
ConfigResult load_config(const std::string& path);
// The same from TOML text (a recording's config): `name` names it in errors, relative paths are
// resolved against base_dir.
ConfigResult load_config_text(const std::string& text, const std::string& name,
                              const std::string& base_dir);

// `--pose-source rtde://HOST[:PORT]`: poses from a UR controller, overriding the config.
// Returns an error message, empty on success.
std::string set_rtde_pose_source(Config* config, const std::string& url);
// `--pose-source URL`: rtde://HOST[:PORT], can:IFACE, can:fd:N or candump:FILE.
std::string set_pose_source_url(Config* config, const std::string& url);

// The simulator's configuration for a run: the [sim] table with the rig (fan, calibration)
// taken from the run's config, so the images it draws are those the pipeline expects.
SimConfig sim_config_for(const Config& config);

}  // namespace echosight

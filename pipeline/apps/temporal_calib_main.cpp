// echosight-temporal-calib: the video-to-pose time offset from a sweep over a flat bottom
// (docs/temporal-calibration.md), for the rig config's sync.time_offset_s.
//   echosight-temporal-calib --sim [--config FILE] [--delay S]    simulated (preset flat_bottom)
//   echosight-temporal-calib --mha FILE [--config FILE]            a PLUS recording
//   echosight-temporal-calib --video-seq-file V.mha --tracker-seq-file T.mha [--config FILE]
//                                                PLUS's two-file form (as its TemporalCalibration)
#include <cstdio>
#include <fstream>
#include <string>

#include "pipeline/cli/cli_app.h"
#include "pipeline/config/config.h"
#include "pipeline/eval/temporal_calibration.h"
#include "pipeline/eval/temporal_signals.h"
#include "pipeline/sources/mha_pair.h"
#include "pipeline/sources/mha_sequence.h"

using namespace echosight;

int main(int argc, char** argv) {
  cli::App app{
      "echosight-temporal-calib: estimate the video-to-pose time offset from a scan of a "
      "flat bottom (PLUS TemporalCalibrationAlgo method); prints sync.time_offset_s"};
  bool sim = false;
  std::string config_path, mha_path, video_path, tracker_path, out_path, signals_path;
  std::string tool = "ProbeToTracker", reference = "ReferenceToTracker";
  double delay = 0, max_lag = 0.5;
  bool have_delay = false;
  auto* simf = app.add_flag("--sim", sim,
                            "simulate the scan: --config's [sim] (default: preset flat_bottom)");
  app.add_option("--config", config_path,
                 "echosightd config: the fan geometry (and for --sim the scene and motion)");
  auto* mhaf = app.add_option("--mha", mha_path, "PLUS sequence metafile (.mha / .igs.mha)");
  simf->excludes(mhaf);
  auto* videof = app.add_option(
      "--video-seq-file", video_path,
      "PLUS's two-file form: the video buffer (.mha / .mhd with images; its transforms, if any, "
      "are not used), as PLUS TemporalCalibration's --video-seq-file");
  auto* trackerf = app.add_option(
      "--tracker-seq-file", tracker_path,
      "PLUS's two-file form: the tracker buffer (DimSize 0 0 N, the --tool / --reference "
      "transforms per sample; any rate, INVALID samples skipped), on the video's clock");
  videof->needs(trackerf);
  trackerf->needs(videof);
  videof->excludes(simf)->excludes(mhaf);
  trackerf->excludes(simf)->excludes(mhaf);
  app.add_option("--delay", delay, "--sim: set sim.video_delay_s (the offset to find is -delay)")
      ->each([&](const std::string&) { have_delay = true; });
  app.add_option("--tool", tool,
                 "--mha / --tracker-seq-file: tool transform name (default ProbeToTracker)");
  app.add_option("--reference", reference,
                 "--mha / --tracker-seq-file: reference transform ('' = tool as is)");
  app.add_option("--max-lag", max_lag, "search +- this many seconds (default 0.5)")
      ->check(cli::PositiveNumber);
  app.add_option("--out", out_path, "write a TOML snippet: [sync] time_offset_s = ...");
  app.add_option("--signals", signals_path, "write the two signals as CSV (kind,t_s,value)");
  ECHOSIGHT_CLI_PARSE(app, argc, argv);
  if (!sim && mha_path.empty() && video_path.empty()) {
    std::fprintf(stderr,
                 "echosight-temporal-calib: give --sim, --mha FILE or --video-seq-file V "
                 "--tracker-seq-file T (see --help)\n");
    return 2;
  }
  try {
    Config cfg;
    if (!config_path.empty()) {
      const ConfigResult cr = load_config(config_path);
      if (!cr.errors.empty()) {
        for (const std::string& e : cr.errors) std::fprintf(stderr, "%s\n", e.c_str());
        return 2;
      }
      cfg = cr.config;
    } else {
      cfg = load_config("").config;
      cfg.sim = flat_bottom_sim_config();
    }
    TemporalSignals s;
    if (sim) {
      SimConfig sc = sim_config_for(cfg);
      if (have_delay) sc.video_delay_s = delay;
      std::printf(
          "simulating: video_delay_s %.4f s (expect time_offset_s %.4f), %s motion\n",
          sc.video_delay_s, -sc.video_delay_s,
          sc.trajectory.kind == SimTrajectoryConfig::Kind::kVertical ? "vertical" : "non-vertical");
      s = temporal_signals_from_sim(Simulation::create(sc));
    } else {
      const FanGeometry fan = config_path.empty() ? FanGeometry{} : cfg.fan;
      MhaPoseOptions po;
      po.tool = tool;
      po.reference = reference;
      FanGeometry use = fan;
      const std::string& frames_path = video_path.empty() ? mha_path : video_path;
      const std::string& poses_path = video_path.empty() ? mha_path : tracker_path;
      if (config_path.empty()) {
        MhaSequence seq(frames_path);
        use = linear_fan_for(seq.width(), seq.height());
      }
      s = temporal_signals_from_mha_pair(frames_path, poses_path, use, po);
      if (!video_path.empty())
        std::printf("two-file form: %s\n",
                    describe_mha_pair(
                        check_mha_pair(MhaSequence(video_path), MhaSequence(tracker_path), po))
                        .c_str());
    }
    TemporalCalibOptions o;
    o.max_lag_s = max_lag;
    const TemporalCalibResult r = estimate_time_offset(s, o);
    std::printf(
        "frames with a bottom line: %zu, poses: %zu; line swing %.1f px, pose swing "
        "%.2f mm\n",
        s.video.size(), r.poses_used, r.video_swing_px, 1e3 * r.pose_swing);
    std::printf("best lag: normalised SSD %.4f, correlation %.4f over %zu frames\n", r.ssd,
                r.correlation, r.frames_used);
    std::printf("sync.time_offset_s = %.5f\n", r.offset_s);
    if (!r.reliable)
      std::fprintf(stderr, "echosight-temporal-calib: NOT RELIABLE: %s\n", r.why.c_str());
    if (!out_path.empty()) {
      std::ofstream f(out_path);
      f << "# echosight-temporal-calib" << (r.reliable ? "" : " (NOT RELIABLE: " + r.why + ")")
        << ": normalised SSD " << r.ssd << ", correlation " << r.correlation << ", "
        << r.frames_used << " frames\n[sync]\ntime_offset_s = " << r.offset_s << "\n";
      if (!f) throw std::runtime_error(out_path + ": cannot write");
    }
    if (!signals_path.empty()) {
      std::ofstream f(signals_path);
      f << "kind,t_s,value\n";
      for (std::size_t i = 0; i < s.video.size(); ++i)
        f << "video_px," << s.video_t_s[i] << "," << s.video[i] << "\n";
      for (std::size_t i = 0; i < s.pose_t_s.size(); ++i)
        f << "pose_m," << s.pose_t_s[i] << "," << r.pose_signal[i] << "\n";
    }
    return r.reliable ? 0 : 3;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "echosight-temporal-calib: %s\n", e.what());
    return 1;
  }
}

// Config loading: defaults, every kind of bad key gets an error naming file, line, key and why.
#include "pipeline/config/config.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "tests/unit/example_config.h"

using namespace echosight;

namespace {

std::string write_temp(const std::string& name, const std::string& text) {
  const auto p = std::filesystem::temp_directory_path() / name;
  std::ofstream(p) << text;
  return p.string();
}

bool any_contains(const std::vector<std::string>& errs, const std::string& needle) {
  for (const auto& e : errs)
    if (e.find(needle) != std::string::npos) return true;
  return false;
}

std::string joined(const std::vector<std::string>& errs) {
  std::string s;
  for (const auto& e : errs) s += e + "\n";
  return s;
}

}  // namespace

TEST(Config, DefaultsAreTheSimulatedScanAndValid) {
  const ConfigResult r = load_config("");
  EXPECT_TRUE(r.errors.empty()) << joined(r.errors);
  EXPECT_EQ(r.config.frames.source, "sim");
  EXPECT_EQ(r.config.poses.source, "sim");
  EXPECT_NEAR(r.config.range_mm_per_px(), 0.22, 1e-9);
  EXPECT_EQ(r.config.threads.size(), kThreadNames.size());
}

TEST(Config, ReadsKeysAndResolvesPathsRelativeToTheFile) {
  const std::string p = write_temp("es_cfg_ok.toml",
                                   "[frames]\nsource = \"mha\"\npath = \"rec.mha\"\n"
                                   "[poses]\nsource = \"mha\"\n"
                                   "[echo]\nbeams = 128\nthreshold_abs = 80\n"
                                   "[voxel]\nsize_m = 0.002\n"
                                   "[threads.echo_filter]\ncore = 1\npriority = 80\n");
  const ConfigResult r = load_config(p);
  EXPECT_TRUE(r.errors.empty()) << joined(r.errors);
  EXPECT_EQ(r.config.echo.beams, 128);
  EXPECT_DOUBLE_EQ(r.config.echo.threshold_abs, 80);
  EXPECT_DOUBLE_EQ(r.config.voxel.size_m, 0.002);
  EXPECT_EQ(r.config.threads.at("echo_filter").core, 1);
  EXPECT_EQ(r.config.frames.path, (std::filesystem::temp_directory_path() / "rec.mha").string());
  EXPECT_EQ(r.config.poses.path, r.config.frames.path) << "mha poses default to the frames' file";
}

TEST(Config, UnknownKeyIsAnErrorWithASuggestion) {
  const std::string p = write_temp("es_cfg_typo.toml", "[echo]\n\nthreshhold_abs = 50\n");
  const ConfigResult r = load_config(p);
  ASSERT_EQ(r.errors.size(), 1u) << joined(r.errors);
  EXPECT_TRUE(any_contains(r.errors, "es_cfg_typo.toml:3: echo.threshhold_abs: unknown key"))
      << joined(r.errors);
  EXPECT_TRUE(any_contains(r.errors, "did you mean echo.threshold_abs")) << joined(r.errors);
}

TEST(Config, UnknownThreadNameIsAnError) {
  const ConfigResult r = load_config(write_temp("es_cfg_thr.toml", "[threads.graber]\ncore = 0\n"));
  EXPECT_TRUE(any_contains(r.errors, "threads.graber.core: unknown key")) << joined(r.errors);
}

TEST(Config, WrongTypesAndRangesNameTheKey) {
  const ConfigResult r =
      load_config(write_temp("es_cfg_bad.toml",
                             "[echo]\nbeams = 5000\nnoise_k = \"six\"\n"
                             "[voxel]\nsize_m = -1\n"
                             "[fan]\nangles_deg = [48, -48]\norigin_px = [1, 2, 3]\n"
                             "[frames]\nsource = \"camera\"\n"));
  EXPECT_TRUE(any_contains(r.errors, "echo.beams: expected an integer in [1, 1024], got 5000"))
      << joined(r.errors);
  EXPECT_TRUE(any_contains(r.errors, "echo.noise_k: expected a number, got a string"))
      << joined(r.errors);
  EXPECT_TRUE(any_contains(r.errors, "voxel.size_m: expected a number in")) << joined(r.errors);
  EXPECT_TRUE(any_contains(r.errors, "angles_deg: max must exceed min")) << joined(r.errors);
  EXPECT_TRUE(any_contains(r.errors, "fan.origin_px: expected an array of 2 numbers"))
      << joined(r.errors);
  EXPECT_TRUE(any_contains(r.errors, "frames.source: \"camera\" is not one of"))
      << joined(r.errors);
}

TEST(Config, SyntaxErrorGivesLineAndColumn) {
  const ConfigResult r = load_config(write_temp("es_cfg_syntax.toml", "[echo]\nbeams = = 3\n"));
  ASSERT_EQ(r.errors.size(), 1u);
  EXPECT_TRUE(any_contains(r.errors, "es_cfg_syntax.toml:2:")) << joined(r.errors);
}

TEST(Config, MissingFileAndInconsistentSources) {
  EXPECT_TRUE(any_contains(load_config("/nonexistent.toml").errors, "no such file"));
  const ConfigResult r = load_config(write_temp("es_cfg_src.toml", "[poses]\nsource = \"csv\"\n"));
  EXPECT_TRUE(any_contains(r.errors, "poses.path")) << joined(r.errors);
  EXPECT_TRUE(any_contains(r.errors, "simulator provides frames and poses together"))
      << joined(r.errors);
}

TEST(Config, RejectsANonRigidProbeToFlange) {
  const ConfigResult r = load_config(
      write_temp("es_cfg_rigid.toml",
                 "[calibration]\nprobe_to_flange = [2,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]\n"));
  EXPECT_TRUE(any_contains(r.errors, "calibration.probe_to_flange: not a rigid transform"))
      << joined(r.errors);
}

// The shipped example configs stay valid, and the written-out defaults equal the built-in ones.
TEST(Config, ShippedExamplesAreValid) {
  for (const char* f : {"sim-default.toml", "plus-nwire.toml"}) {
    const ConfigResult r = load_config(example_with_data_dir(f));
    EXPECT_TRUE(r.errors.empty()) << f << "\n" << joined(r.errors);
  }
  const Config def = load_config("").config;
  const Config file =
      load_config(std::string(ECHOSIGHT_SOURCE_DIR) + "/systemd/examples/sim-default.toml").config;
  EXPECT_TRUE(def.probe_to_flange.isApprox(file.probe_to_flange, 1e-12))
      << "sim-default.toml's bracket drifted";
  EXPECT_TRUE(def.image_to_probe.isApprox(file.image_to_probe, 1e-12));
  EXPECT_EQ(def.echo.noise_k, file.echo.noise_k);
  EXPECT_EQ(def.voxel.capacity, file.voxel.capacity);
}

TEST(Config, BrokenInferenceKeysNameTheKey) {
  const ConfigResult r = load_config(
      write_temp("es_cfg_inf.toml",
                 "[inference]\nenabled = true\nbudget_s = -1\nroi_min_m = [1, 0, 0]\n"
                 "roi_max_m = [0, 1, 1]\nmin_region_points = 500\nmax_region_points = 100\n"
                 "rotations = 0\n"));
  EXPECT_TRUE(any_contains(r.errors, "inference.rotations")) << joined(r.errors);
  EXPECT_TRUE(any_contains(r.errors, "inference.budget_s")) << joined(r.errors);
  EXPECT_TRUE(any_contains(r.errors, "inference.roi_min_m")) << joined(r.errors);
  EXPECT_TRUE(any_contains(r.errors, "inference.min_region_points")) << joined(r.errors);
}

// The live-capture keys: out of range or of the wrong type, each named with its file line.
TEST(Config, CaptureKeysOutOfRangeAreNamed) {
  const ConfigResult r =
      load_config(write_temp("es_cfg_capture.toml",
                             "[frames]\nstream_reconnect_s = 0\nstream_decoder = \"gstreamer\"\n"
                             "[poses]\ncan_capture_latency_s = \"soon\"\n"));
  std::string all;
  for (const auto& e : r.errors) all += e + "\n";
  EXPECT_NE(all.find("frames.stream_reconnect_s"), std::string::npos) << all;
  EXPECT_NE(all.find("frames.stream_decoder"), std::string::npos) << all;
  EXPECT_NE(all.find("gstreamer"), std::string::npos) << all;
  EXPECT_NE(all.find("poses.can_capture_latency_s"), std::string::npos) << all;
  EXPECT_NE(all.find(":2:"), std::string::npos) << all;
}

TEST(Config, StreamDecoderDefaultsToTheOwnReader) {
  EXPECT_EQ(Config().frames.stream_decoder, "y4m");
  const ConfigResult r =
      load_config(write_temp("es_cfg_decoder.toml", "[frames]\nstream_decoder = \"ffmpeg\"\n"));
  ASSERT_TRUE(r.errors.empty()) << r.errors.front();
  EXPECT_EQ(r.config.frames.stream_decoder, "ffmpeg");
}

TEST(Config, TraceAndHeapReserveKeys) {
  const ConfigResult ok = load_config(
      write_temp("es_cfg_trace.toml", "[run]\nheap_reserve_mib = 64\n[dds]\nframe_trace = true\n"));
  ASSERT_TRUE(ok.errors.empty()) << ok.errors.front();
  EXPECT_TRUE(ok.config.dds.frame_trace);
  EXPECT_DOUBLE_EQ(ok.config.run.heap_reserve_mib, 64);
  EXPECT_FALSE(Config().dds.frame_trace) << "the trace topic is off by default";
  const ConfigResult bad = load_config(write_temp(
      "es_cfg_trace_bad.toml", "[run]\nheap_reserve_mib = -1\n[dds]\nframe_trace = 3\n"));
  std::string all;
  for (const auto& e : bad.errors) all += e + "\n";
  EXPECT_NE(all.find("run.heap_reserve_mib"), std::string::npos) << all;
  EXPECT_NE(all.find("dds.frame_trace"), std::string::npos) << all;
}

TEST(Config, CompletionKeys) {
  const ConfigResult ok = load_config(write_temp(
      "es_cfg_completion.toml",
      "[inference]\nenabled = true\nweights = \"seg.esw\"\n[inference.completion]\nenabled = "
      "true\nweights = \"gen.esw\"\nbudget_s = 0.2\nmax_input_points = 800\nsor_k = 0\non_ray = "
      "false\nsymmetry_gap = 0.05\n"));
  ASSERT_TRUE(ok.errors.empty()) << ok.errors.front();
  const auto& c = ok.config.inference.completion;
  EXPECT_TRUE(c.enabled);
  EXPECT_NE(c.weights.find("gen.esw"), std::string::npos);
  EXPECT_DOUBLE_EQ(c.budget_s, 0.2);
  EXPECT_EQ(c.max_input_points, 800);
  EXPECT_EQ(c.sor_k, 0);
  EXPECT_FALSE(c.on_ray);
  EXPECT_TRUE(c.keep_input);
  EXPECT_TRUE(c.view_consistency);
  EXPECT_TRUE(c.symmetry);
  EXPECT_DOUBLE_EQ(c.symmetry_gap, 0.05);
  const ConfigResult bad = load_config(write_temp(
      "es_cfg_completion_bad.toml",
      "[inference]\nenabled = false\n[inference.completion]\nenabled = true\nbudget_s = "
      "-1\nerosion = "
      "\"x\"\nsor_sigma = 1e9\nkeep_input = 3\nsymmetry = \"yes\"\nsymmetry_gap = -0.1\n"));
  std::string all;
  for (const auto& e : bad.errors) all += e + "\n";
  for (const char* key : {"inference.completion.enabled", "inference.completion.budget_s",
                          "inference.completion.erosion", "inference.completion.sor_sigma",
                          "inference.completion.keep_input", "inference.completion.symmetry",
                          "inference.completion.symmetry_gap"})
    EXPECT_NE(all.find(key), std::string::npos) << key << " not named in:\n" << all;
}

// Issue #23: the default run is the paper's whole pipeline: segmentation and completion on,
// with the shipped weights when the config names none; turning segmentation off turns the
// completion it feeds off too, without an error, unless the file asked for completion.
TEST(Config, TheDefaultRunLabelsAndCompletesWithTheShippedWeights) {
  EXPECT_TRUE(Config().inference.enabled);
  EXPECT_TRUE(Config().inference.completion.enabled);
  const ConfigResult d = load_config("");
  ASSERT_TRUE(d.errors.empty()) << joined(d.errors);
  const auto& i = d.config.inference;
  ASSERT_TRUE(i.enabled && i.completion.enabled);
  EXPECT_TRUE(i.weights.ends_with("/pointnet_seg_cpu.esw")) << i.weights;
  EXPECT_TRUE(i.completion.weights.ends_with("/mvpcc_cpu.esw")) << i.completion.weights;
  EXPECT_TRUE(std::filesystem::is_regular_file(i.weights)) << i.weights;
  EXPECT_TRUE(std::filesystem::is_regular_file(i.completion.weights)) << i.completion.weights;
  // ECHOSIGHT_WEIGHTS_DIR comes first.
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "es_cfg_weights";
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "pointnet_seg_cpu.esw") << "x";
  setenv("ECHOSIGHT_WEIGHTS_DIR", dir.c_str(), 1);
  const ConfigResult e = load_config("");
  unsetenv("ECHOSIGHT_WEIGHTS_DIR");
  ASSERT_TRUE(e.errors.empty()) << joined(e.errors);
  EXPECT_EQ(e.config.inference.weights, (dir / "pointnet_seg_cpu.esw").string());
  EXPECT_NE(e.config.inference.completion.weights.find("mvpcc_cpu.esw"), std::string::npos)
      << "not in that folder: found in the next";
  const ConfigResult off =
      load_config(write_temp("es_cfg_inf_off.toml", "[inference]\nenabled = false\n"));
  ASSERT_TRUE(off.errors.empty()) << joined(off.errors);
  EXPECT_FALSE(off.config.inference.enabled);
  EXPECT_FALSE(off.config.inference.completion.enabled);
}

// Issue #24: [output] checkpoint_s, read and its bad values named; [threads.checkpoint] known.
TEST(Config, CheckpointKeysAreReadAndBadOnesNamed) {
  EXPECT_DOUBLE_EQ(Config().output.checkpoint_s, 10.0);
  const ConfigResult ok = load_config(write_temp(
      "es_cfg_ckpt.toml", "[output]\ncheckpoint_s = 2.5\n[threads.checkpoint]\ncore = 0\n"));
  ASSERT_TRUE(ok.errors.empty()) << joined(ok.errors);
  EXPECT_DOUBLE_EQ(ok.config.output.checkpoint_s, 2.5);
  EXPECT_EQ(ok.config.thread("checkpoint").core, 0);
  for (const char* bad :
       {"checkpoint_s = -1", "checkpoint_s = \"often\"", "checkpoint_s = 1e9", "checkpont_s = 5"}) {
    const ConfigResult r =
        load_config(write_temp("es_cfg_ckpt_bad.toml", std::string("[output]\n") + bad + "\n"));
    EXPECT_TRUE(any_contains(r.errors, "output.checkpo")) << bad << ": " << joined(r.errors);
  }
}

// Issue #22: the evidence map's keys and the shadow cue; the turbid-water profile loads.
TEST(Config, EvidenceMapKeysAreReadAndBadOnesNamed) {
  const Config d;
  EXPECT_TRUE(d.voxel.occupancy.enabled) << "the evidence map is on by default";
  EXPECT_EQ(d.voxel.occupancy.min_cluster, 1) << "the turbid-water cues are off by default";
  EXPECT_EQ(d.voxel.occupancy.min_persistent, 0);
  EXPECT_EQ(d.voxel.occupancy.graze_run, 2) << "the clear-water grazing cue is on";
  EXPECT_EQ(d.voxel.occupancy.graze_recent_frames, 200);
  EXPECT_EQ(d.echo.look_past_grey, 0.0);
  const ConfigResult ok = load_config(write_temp(
      "es_cfg_occ.toml",
      "[echo]\nlook_past_grey = 20\n[voxel.occupancy]\nhit = 1.0\nmiss = -0.5\nthreshold = 0.5\n"
      "carve_margin_m = 0.002\ncarve_radius_m = 0.001\nmin_cluster = 5\nmax_ray_m = 0.3\n"
      "min_persistent = 20\npersistent_frames = 4\ngraze_run = 3\ngraze_recent_frames = 50\n"));
  ASSERT_TRUE(ok.errors.empty()) << ok.errors.front();
  EXPECT_FLOAT_EQ(ok.config.voxel.occupancy.hit, 1.0f);
  EXPECT_FLOAT_EQ(ok.config.voxel.occupancy.miss, -0.5f);
  EXPECT_FLOAT_EQ(ok.config.voxel.occupancy.threshold, 0.5f);
  EXPECT_DOUBLE_EQ(ok.config.voxel.occupancy.carve_radius_m, 0.001);
  EXPECT_EQ(ok.config.voxel.occupancy.min_cluster, 5);
  EXPECT_EQ(ok.config.voxel.occupancy.min_persistent, 20);
  EXPECT_EQ(ok.config.voxel.occupancy.persistent_frames, 4);
  EXPECT_EQ(ok.config.voxel.occupancy.graze_run, 3);
  EXPECT_EQ(ok.config.voxel.occupancy.graze_recent_frames, 50);
  EXPECT_DOUBLE_EQ(ok.config.echo.look_past_grey, 20);
  const ConfigResult bad = load_config(
      write_temp("es_cfg_occ_bad.toml",
                 "[echo]\nlook_past_grey = -1\n[voxel.occupancy]\nmiss = 0.4\nthreshold = 9\n"
                 "min_cluster = 0\nmin_persistent = -3\npersistent_frames = 0\ngraze_run = "
                 "17\ngraze_recent_frames = -1\n"));
  std::string all;
  for (const auto& e : bad.errors) all += e + "\n";
  for (const char* key : {"echo.look_past_grey", "voxel.occupancy.miss",
                          "voxel.occupancy.threshold", "voxel.occupancy.min_cluster",
                          "voxel.occupancy.min_persistent", "voxel.occupancy.persistent_frames",
                          "voxel.occupancy.graze_run", "voxel.occupancy.graze_recent_frames"})
    EXPECT_NE(all.find(key), std::string::npos) << key << " in\n" << all;
  const ConfigResult profile =
      load_config(ECHOSIGHT_SOURCE_DIR "/systemd/examples/turbid-water.toml");
  ASSERT_TRUE(profile.errors.empty()) << profile.errors.front();
  EXPECT_EQ(profile.config.voxel.occupancy.min_cluster, 5);
  EXPECT_EQ(profile.config.voxel.occupancy.graze_run, 0);
}

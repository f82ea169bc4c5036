// echosight-sim-video: the scanner's video output for the simulated scan. Renders the frames of
// the scan an echosightd config describes ([sim], [fan], [calibration]: the same scan
// echosight-bridge-sim plays on the CAN bus) and writes them as a YUV4MPEG2 stream to a named
// pipe in real time, or to a file as fast as it can. With the bridge simulator started on the
// same --start-ns, frame k leaves at the time the bridge sends frame-sync pulse k, plus
// --latency-ms (the capture path's delay). Faults on a schedule model a misbehaving capture
// path (docs/simulator.md, "Video output").
#include <signal.h>
#include <time.h>

#include <atomic>
#include <cstdio>
#include <string>
#include <vector>

#include "pipeline/cli/cli_app.h"
#include "pipeline/config/config.h"
#include "pipeline/runtime/timed_spec.h"
#include "pipeline/sim/sim_sources.h"
#include "pipeline/sim/simulation.h"
#include "pipeline/tools/frame_render_ahead.h"
#include "pipeline/tools/y4m_stream.h"

using namespace echosight;

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop = true; }

struct VideoFault {
  enum Kind { kStall, kDouble, kTorn } kind;
  double t_s = 0;
  double arg = 0;     // stall: seconds; double: frames; torn: unused
  bool done = false;  // double, torn: applied once, at the first frame at or after t_s
};

bool parse_video_fault(const std::string& s, VideoFault* f, std::string* err) {
  TimedSpec spec;
  if (!parse_timed_spec(s, &spec, err)) return false;
  if (spec.name == "stall")
    f->kind = VideoFault::kStall, f->arg = 1.0;
  else if (spec.name == "double")
    f->kind = VideoFault::kDouble, f->arg = 30;
  else if (spec.name == "torn")
    f->kind = VideoFault::kTorn, f->arg = 0;
  else {
    *err = "\"" + s + "\": unknown fault \"" + spec.name + "\" (stall, double, torn)";
    return false;
  }
  f->t_s = spec.t_s;
  if (spec.arg && (!parse_spec_number(*spec.arg, &f->arg) || !(f->arg > 0))) {
    *err = "\"" + s + "\": the argument must be a number > 0";
    return false;
  }
  return true;
}

void sleep_until(TimeNs t) {
  timespec ts{static_cast<time_t>(t / kNsPerSecond), static_cast<long>(t % kNsPerSecond)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) != 0 && !g_stop) {
  }
}

}  // namespace

int main(int argc, char** argv) {
  cli::App app{
      "echosight-sim-video: the simulated scanner's video output. Writes the scan's frames as a\n"
      "YUV4MPEG2 stream (what OpenCV / FFmpeg read) to a named pipe in real time, or to a file\n"
      "unpaced. Pair it with echosight-bridge-sim on the same --start-ns. See docs/simulator.md."};
  std::string config_path, out;
  double duration = 0, latency_ms = 5;
  int render_ahead = 32;
  long long start_ns = -1;
  std::vector<std::string> fault_args;
  bool quiet = false;
  app.add_option("--config", config_path,
                 "echosightd config whose [sim] table and rig define the scan")
      ->check(cli::ExistingFile);
  app.add_option("--out", out, "a FIFO (paced, as a capture device) or a file (unpaced)")
      ->required();
  app.add_option("--start-ns", start_ns,
                 "CLOCK_MONOTONIC ns of scan time 0 (default: now + 0.05 s); give the bridge "
                 "simulator the same");
  app.add_option("--latency-ms", latency_ms,
                 "capture latency: frame k leaves this long after pulse k")
      ->check(cli::Range(0.0, 1000.0))
      ->capture_default_str();
  app.add_option("--render-ahead", render_ahead,
                 "frames rendered ahead of the one being sent (a render thread; each holds one "
                 "frame of memory), so a slow frame does not make the output late")
      ->check(cli::Range(1, 1024))
      ->capture_default_str();
  app.add_option("--duration", duration, "seconds of video (0: the whole scan)")
      ->check(cli::NonNegativeNumber);
  app.add_option(
      "--fault", fault_args,
      "NAME@SECONDS[:ARG], repeatable. stall (no frames for ARG s, default 1: they are lost), "
      "double (the next ARG frames, default 30, each sent twice: twice the rate), torn (one "
      "frame cut off half way, then the link drops and comes back 0.1 s later)");
  app.add_flag("-q,--quiet", quiet, "no summary line");
  ECHOSIGHT_CLI_PARSE(app, argc, argv);

  std::vector<VideoFault> faults;
  for (const std::string& s : fault_args) {
    VideoFault f{};
    std::string err;
    if (!parse_video_fault(s, &f, &err)) {
      std::fprintf(stderr, "echosight-sim-video: --fault %s\n", err.c_str());
      return 2;
    }
    faults.push_back(f);
  }
  ConfigResult cr = load_config(config_path);
  if (!cr.errors.empty()) {
    for (const auto& e : cr.errors) std::fprintf(stderr, "echosight-sim-video: %s\n", e.c_str());
    return 2;
  }
  try {
    auto sim = Simulation::create(sim_config_for(cr.config));
    SimFrameSource frames(sim);
    const double fps = sim->config().fps;
    Y4mStream stream(out, frames.width(), frames.height(), fps);
    const bool paced = stream.is_pipe();
    const TimeNs start = start_ns >= 0 ? start_ns : monotonic_ns() + 50'000'000;
    const TimeNs latency = ns_from_seconds(latency_ms * 1e-3);
    const TimeNs end = duration > 0 ? ns_from_seconds(duration) : INT64_MAX;
    const TimeNs period = static_cast<TimeNs>(1e9 / fps);
    const std::size_t frame_bytes =
        static_cast<std::size_t>(frames.width()) * static_cast<std::size_t>(frames.height());
    std::uint64_t stalled = 0, doubled = 0, copies_late = 0, torn = 0, late = 0, rejected = 0;
    TimeNs torn_until = -1;
    double double_left = 0;
    FrameInfo info;
    // Behind its schedule (rendering slower than real time for a while), the render thread
    // passes over the frames whose time to leave has gone, so it spends its time on frames
    // that can still leave on time; they count as late.
    std::atomic<std::uint64_t> skipped_late{0};
    auto skip_late = [&] {
      if (!paced) return;
      const std::uint64_t n = frames.skip_before(monotonic_ns() - start - latency);
      skipped_late.fetch_add(n, std::memory_order_relaxed);
    };
    FrameRenderAhead ahead(frames, static_cast<std::size_t>(render_ahead), skip_late);
    ahead.start();
    // Only now: a SIGINT / SIGTERM during the start-up above (building the simulation takes
    // seconds) ends the program at once (the default action); from here the loop sees it and
    // closes the stream and prints the summary.
    ::signal(SIGINT, on_signal);
    ::signal(SIGTERM, on_signal);
    const std::uint8_t* img = nullptr;
    while (!g_stop) {
      ahead.release();
      const FrameSource::ReadResult r = ahead.next(&img, &info, 100'000'000);
      if (r == FrameSource::ReadResult::kEnd) break;
      if (r == FrameSource::ReadResult::kRetry) continue;
      if (r != FrameSource::ReadResult::kFrame) {
        ++rejected;
        continue;
      }
      const TimeNs t = info.t_capture_ns;
      if (t > end) break;
      const TimeNs due = start + t + latency;
      if (paced) {
        // A frame rendered too late to leave on time is dropped, as a capture device drops
        // one: sent late it would arrive nearer a later frame-sync pulse and take that
        // pulse's pose. An eighth of a period stays well inside the receiver's quarter
        // period tolerance (PulseMatchedFrameSource). Checked once it is due, so that a late
        // wake-up on a loaded machine counts as well as a late render. It is dropped before
        // the faults are looked at, so a fault scheduled on it applies to the next frame sent.
        sleep_until(due);
        if (monotonic_ns() > due + period / 8) {
          ++late;
          continue;
        }
      }
      const double ts = static_cast<double>(t) * 1e-9;
      bool stall = false, tear = false;
      for (VideoFault& f : faults) {
        if (f.kind == VideoFault::kStall) {
          stall = stall || (ts >= f.t_s && ts < f.t_s + f.arg);
        } else if (!f.done && ts >= f.t_s) {
          f.done = true;
          if (f.kind == VideoFault::kDouble)
            double_left = f.arg;
          else
            tear = true;
        }
      }
      if (stall) {
        ++stalled;
        continue;
      }
      if (torn_until >= 0 && t < torn_until) continue;  // the link is down
      if (tear) {
        stream.write_torn_frame(img, frame_bytes / 2);
        torn_until = t + ns_from_seconds(0.1);
        ++torn;
        continue;
      }
      stream.write_frame(img);
      if (double_left > 0) {
        double_left -= 1;
        // The second copy leaves half a period after the first, between two pulses; woken
        // late it would land on the next pulse, so it is skipped (counted: copies_late).
        if (paced) sleep_until(due + period / 2);
        if (paced && monotonic_ns() > due + period / 2 + period / 8) {
          ++copies_late;
        } else {
          stream.write_frame(img);
          ++doubled;
        }
      }
    }
    ahead.stop();
    late += skipped_late.load(std::memory_order_relaxed);
    if (!quiet)
      std::fprintf(
          stderr,
          "echosight-sim-video: %llu frames written, %llu lost with no reader, %llu "
          "stalled, %llu doubled (%llu second copies skipped late), %llu torn, %llu late, %llu "
          "dropped with the pipe full, %llu rejected by the grab model, %llu connections\n",
          static_cast<unsigned long long>(stream.written()),
          static_cast<unsigned long long>(stream.lost_no_reader()),
          static_cast<unsigned long long>(stalled), static_cast<unsigned long long>(doubled),
          static_cast<unsigned long long>(copies_late), static_cast<unsigned long long>(torn),
          static_cast<unsigned long long>(late),
          static_cast<unsigned long long>(stream.dropped_reader_behind()),
          static_cast<unsigned long long>(rejected),
          static_cast<unsigned long long>(stream.connects()));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "echosight-sim-video: %s\n", e.what());
    return 1;
  }
  return 0;
}

#include "bench/scan_rays.h"

#include <algorithm>
#include <exception>
#include <memory>

#include "bench/fan_frames.h"
#include "pipeline/apps/source_factory.h"
#include "pipeline/echo/back_projector.h"
#include "pipeline/echo/echo_filter.h"
#include "pipeline/stages/synchronizer_stage.h"

namespace echosight::bench {

RayScan simulator_scan_rays(const Config& config, double fps, int max_frames, std::string* why) {
  why->clear();
  RayScan scan;
  Config c = quick_simulated_scan(config);
  c.sim.fps = fps;
  try {
    Sources s = make_sources(c);
    // The simulated sources are independent views of one deterministic scan, so all poses can
    // be read first and each frame then matched to its bracketing pair.
    std::vector<PoseSample> poses;
    int retries = 0;
    for (;;) {
      PoseSample p;
      PoseReject reject = PoseReject::kNone;
      const PoseSource::ReadResult r = s.poses->read(&p, &reject, nullptr);
      if (r == PoseSource::ReadResult::kEnd) break;
      if (r == PoseSource::ReadResult::kPose) poses.push_back(p);
      if (r == PoseSource::ReadResult::kRetry && ++retries > 100000) break;
    }
    std::sort(poses.begin(), poses.end(), [](const PoseSample& a, const PoseSample& b) {
      return a.t_sample_ns < b.t_sample_ns;
    });
    if (poses.size() < 2) {
      *why = "the simulator delivered fewer than two poses";
      return {};
    }

    EchoFilter filter(c.fan, c.echo);
    BackProjector projector(c.fan, c.echo.beams, c.image_to_probe, c.probe_to_flange);
    // As Pipeline's constructor: a beam whose search range is empty gets no ray.
    const auto beams = static_cast<std::size_t>(c.echo.beams);
    std::vector<float> r0(beams), r1(beams);
    for (std::size_t b = 0; b < beams; ++b)
      if (!filter.beam_search_range_px(static_cast<int>(b), &r0[b], &r1[b])) r0[b] = 1, r1[b] = 0;
    projector.enable_rays(r0.data(), r1.data());

    const std::size_t bytes = static_cast<std::size_t>(s.frames->width()) * s.frames->height();
    std::vector<std::uint8_t> image(bytes);
    auto batch = std::make_unique<EchoBatchMsg>();
    auto out = std::make_unique<PointBatchMsg>();
    retries = 0;
    std::uint32_t seq = 0;
    while (max_frames <= 0 || static_cast<int>(scan.frames.size()) < max_frames) {
      FrameInfo info;
      const FrameSource::ReadResult r = s.frames->read(image.data(), &info);
      if (r == FrameSource::ReadResult::kEnd) break;
      if (r == FrameSource::ReadResult::kRetry) {
        if (++retries > 1000) break;
        continue;
      }
      if (r != FrameSource::ReadResult::kFrame) continue;
      const TimeNs t = info.t_capture_ns;
      // The synchronizer's bracketing pair; frames outside the pose stream's span are dropped
      // there too.
      const auto after =
          std::lower_bound(poses.begin(), poses.end(), t,
                           [](const PoseSample& p, TimeNs v) { return p.t_sample_ns < v; });
      if (after == poses.begin() || after == poses.end()) continue;
      EchoFrameStats stats;
      batch->header = FrameHeader{};
      batch->header.frame_seq = seq;
      batch->header.count = filter.process(image.data(), batch->echoes, &stats);
      interpolate_pose(*(after - 1), *after, t, batch->header.tracked_to_base_position_m,
                       batch->header.tracked_to_base_xyzw);
      const std::uint32_t n = projector.project(*batch, out.get());
      RayFrame f;
      f.frame_seq = seq++;
      f.points.assign(out->points, out->points + n);
      f.rays.assign(out->rays, out->rays + out->ray_count);
      scan.points += n;
      scan.rays += out->ray_count;
      for (const BeamRay& ray : f.rays) scan.hit_rays += ray.hit;
      scan.frames.push_back(std::move(f));
    }
    if (scan.frames.empty()) {
      *why = "the simulator delivered no frame within the pose stream";
      return {};
    }
    scan.beams = c.echo.beams;
    scan.fps = fps;
    scan.origin = "simulator (quick_sim_config, seed " + std::to_string(c.sim.seed) + ", " +
                  std::to_string(scan.frames.size()) + " consecutive frames at " +
                  std::to_string(static_cast<int>(fps)) + " frames/s)";
  } catch (const std::exception& e) {
    *why = e.what();
    return {};
  }
  return scan;
}

}  // namespace echosight::bench

// The recorder inside a running pipeline, in-process (so ThreadSanitizer sees the record taps:
// the grabber and the pose reader handing copies to the recorder thread, the recorder giving
// frame buffers back): an unpaced simulated scan is recorded frame for frame, and the file's
// frames, read back, are the frames and capture times the pipeline used.
#include <gtest/gtest.h>

#include <filesystem>

#include "pipeline/apps/source_factory.h"
#include "pipeline/config/config.h"
#include "pipeline/graph/pipeline.h"
#include "pipeline/mcap/mcap_reader.h"
#include "pipeline/mcap/ros2_messages.h"
#include "pipeline/record/recorder_stage.h"
#include "pipeline/sim/sim_config.h"

using namespace echosight;

TEST(RecordPipeline, AnUnpacedScanIsRecordedFrameForFrameByTheRecorderThread) {
  ConfigResult cr = load_config("");
  ASSERT_TRUE(cr.errors.empty());
  Config cfg = cr.config;
  cfg.sim = quick_sim_config();
  cfg.sim.trajectory.pass_length_scale = 0.3;  // half the quick scan: ~300 frames
  cfg.run.realtime_playback = false;
  Sources src = make_sources(cfg);
  Pipeline p(cfg, std::move(src.frames), std::move(src.poses), false, false);
  const std::string path =
      (std::filesystem::temp_directory_path() / "es_record_pipeline.mcap").string();
  mcap::McapWriterOptions o;
  o.sync = false;
  mcap::McapWriter writer(path, o);
  RecordParams rp;
  rp.flush_s = 0.02;
  rp.scene_period_s = 0.1;
  RecorderInputs in;
  in.frames = p.add_frame_record_tap(8);  // few buffers: the grabber must wait for the recorder
  in.poses = p.add_pose_record_tap(64);
  in.points = p.add_points_tap(8);
  in.points_missed = p.hash_stage().tap_misses(in.points);
  in.scenes = p.add_snapshot_exchange(false, 1);
  in.upstream = &p.hash_stage();
  in.width = cfg.fan.image_width;
  in.height = cfg.fan.image_height;
  RecorderStage rec(&writer, rp, in);
  p.add_stage(&rec, cfg.thread("recorder"));
  p.start();
  p.join();
  ASSERT_TRUE(writer.close()) << writer.error();
  const auto totals = p.frame_totals();
  ASSERT_GT(totals.used, 50u);
  EXPECT_EQ(rec.frames(), totals.in);
  // Point batches are lossy even here (the voxel hash stage never waits for a tap): what the
  // tap missed is counted as the recorder's drop.
  EXPECT_EQ(rec.point_batches() + rec.dropped(), totals.used);
  EXPECT_EQ(rec.dropped(), p.hash_stage().tap_full());
  EXPECT_GT(rec.scenes(), 0u);

  mcap::McapReader r(path);
  mcap::MessageView m;
  std::uint64_t frames = 0, poses = 0;
  TimeNs last_t = 0;
  while (r.next(&m)) {
    const mcap::ChannelInfo* f = r.channel("/echosight/frames");
    const mcap::ChannelInfo* ps = r.channel("/echosight/probe_pose");
    if (f && m.channel == f->id) {
      mcap::ImageView img;
      const char* why = "";
      ASSERT_TRUE(mcap::decode_image(m.data, m.size, &img, &why)) << why;
      EXPECT_EQ(static_cast<int>(img.width), cfg.fan.image_width);
      EXPECT_GT(static_cast<TimeNs>(m.log_time), last_t) << "frames in capture order";
      last_t = static_cast<TimeNs>(m.log_time);
      ++frames;
    } else if (ps && m.channel == ps->id) {
      ++poses;
    }
  }
  EXPECT_TRUE(r.complete()) << r.damage();
  EXPECT_EQ(frames, totals.in);
  EXPECT_EQ(poses, rec.poses());
  EXPECT_GT(poses, frames);
}

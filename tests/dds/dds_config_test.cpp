// The [dds], [threads.dds_publisher] and [service] config keys: parsed, range-checked, and a bad
// or unknown key named in the error.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "pipeline/config/config.h"

using namespace echosight;

namespace {

ConfigResult load_text(const std::string& name, const std::string& text) {
  const auto p = std::filesystem::temp_directory_path() / ("es_dds_cfg_" + name + ".toml");
  std::ofstream(p) << text;
  return load_config(p.string());
}

bool has_error(const ConfigResult& r, const std::string& what) {
  for (const auto& e : r.errors)
    if (e.find(what) != std::string::npos) return true;
  return false;
}

}  // namespace

TEST(DdsConfig, KeysParse) {
  const ConfigResult r =
      load_text("good",
                "[dds]\nenabled = true\ndomain_id = 7\nscene_rate_hz = 2.5\nstatus_rate_hz = 2\n"
                "frame_points_history = 128\ntap_depth = 32\nmatch_wait_s = 1.5\n"
                "[threads.dds_publisher]\ncore = 0\nrealtime = true\npriority = 10\n"
                "[service]\nstall_timeout_s = 1.0\n");
  ASSERT_TRUE(r.errors.empty()) << r.errors[0];
  const Config& c = r.config;
  EXPECT_TRUE(c.dds.enabled);
  EXPECT_EQ(c.dds.domain_id, 7);
  EXPECT_DOUBLE_EQ(c.dds.scene_rate_hz, 2.5);
  EXPECT_EQ(c.dds.frame_points_history, 128);
  EXPECT_EQ(c.dds.tap_depth, 32);
  EXPECT_DOUBLE_EQ(c.dds.match_wait_s, 1.5);
  EXPECT_EQ(c.thread("dds_publisher").core, 0);
  EXPECT_TRUE(c.thread("dds_publisher").realtime);
  EXPECT_EQ(c.thread("dds_publisher").priority, 10);
  EXPECT_DOUBLE_EQ(c.service.stall_timeout_s, 1.0);
}

TEST(DdsConfig, DefaultsAreOffline) {
  const Config c;
  EXPECT_FALSE(c.dds.enabled) << "an offline run needs no network";
  EXPECT_FALSE(c.dds.security);
}

TEST(DdsConfig, BadKeysAreNamed) {
  const ConfigResult r =
      load_text("bad", "[dds]\ndomain_id = 300\nscene_rat_hz = 1\nsecurity = true\n");
  EXPECT_TRUE(has_error(r, "dds.domain_id")) << (r.errors.empty() ? "" : r.errors[0]);
  EXPECT_TRUE(has_error(r, "dds.scene_rat_hz")) << "unknown key";
  EXPECT_TRUE(has_error(r, "dds.security_dir")) << "security needs the credentials folder";
  const ConfigResult s =
      load_text("sec_domain", "[dds]\ndomain_id = 231\nsecurity = true\nsecurity_dir = \"x\"\n");
  EXPECT_TRUE(has_error(s, "covers domains 0..230"));
}

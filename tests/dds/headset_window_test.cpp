// echosight-headset --window under a virtual X server (Debian's xvfb): the interactive view
// shows the labelled scene in its part colours and the completed object, answers the keys and
// the mouse, and quits on q. Xvfb -fbdir keeps the screen in an XWD file, which this test reads
// back as the screenshot. Skips (with the reason) where Xvfb is not installed; xdotool (for the
// key and mouse steps) is part of the same setup and the test fails without it.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>

#include "pipeline/headset/label_palette.h"
#include "pipeline/imageio/opencv_io.h"
#include "tests/dds/child_process.h"
#include "tests/dds/headset_test_publisher.h"

using namespace echosight;
using namespace echosight::test;
namespace fs = std::filesystem;

namespace headset_window_test {

// An executable named `name` on PATH (and the usual X folders), or "".
std::string find_program(const std::string& name) {
  std::string path = std::getenv("PATH") ? std::getenv("PATH") : "";
  path += ":/usr/bin:/usr/local/bin";
  std::size_t from = 0;
  while (from <= path.size()) {
    const std::size_t colon = std::min(path.find(':', from), path.size());
    const std::string p = path.substr(from, colon - from) + "/" + name;
    if (colon > from && access(p.c_str(), X_OK) == 0) return p;
    from = colon + 1;
  }
  return "";
}

std::uint32_t be32(const std::string& d, std::size_t i) {
  const auto* p = reinterpret_cast<const unsigned char*>(d.data() + i);
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) |
         p[3];
}

// The screen from Xvfb's XWD framebuffer file as BGR, or an empty Mat (*why says why). XWD
// (X11 XWDFileHeader): 25 big-endian CARD32s, the window name, ncolors 12-byte colour entries,
// then the pixels; Xvfb writes a 24-bit-depth ZPixmap with 32 bits a pixel.
cv::Mat read_xwd(const std::string& path, std::string* why) {
  const std::string d = slurp(path);
  if (d.size() < 100) return *why = "short XWD file", cv::Mat();
  const std::uint32_t header = be32(d, 0), format = be32(d, 8), w = be32(d, 16), h = be32(d, 20),
                      byte_order = be32(d, 28), bpp = be32(d, 44), bpl = be32(d, 48),
                      rmask = be32(d, 56), gmask = be32(d, 60), bmask = be32(d, 64),
                      ncolors = be32(d, 76);
  if (format != 2 || bpp != 32 || w == 0 || h == 0 || w > 10000 || h > 10000)
    return *why = "unexpected XWD format " + std::to_string(format) + " bpp " + std::to_string(bpp),
           cv::Mat();
  const std::size_t off = header + std::size_t{ncolors} * 12;
  if (d.size() < off + std::size_t{bpl} * h) return *why = "truncated XWD pixels", cv::Mat();
  auto shift_of = [](std::uint32_t m) {
    int s = 0;
    while (m && !(m & 1)) m >>= 1, ++s;
    return s;
  };
  const int rs = shift_of(rmask), gs = shift_of(gmask), bs = shift_of(bmask);
  cv::Mat img(static_cast<int>(h), static_cast<int>(w), CV_8UC3);
  for (std::uint32_t y = 0; y < h; ++y)
    for (std::uint32_t x = 0; x < w; ++x) {
      const auto* p = reinterpret_cast<const unsigned char*>(d.data() + off + y * bpl + x * 4);
      const std::uint32_t v = byte_order == 0
                                  ? (std::uint32_t{p[3]} << 24) | (std::uint32_t{p[2]} << 16) |
                                        (std::uint32_t{p[1]} << 8) | p[0]
                                  : be32(d, off + y * bpl + x * 4);
      img.at<cv::Vec3b>(static_cast<int>(y), static_cast<int>(x)) =
          cv::Vec3b(static_cast<std::uint8_t>((v & bmask) >> bs),
                    static_cast<std::uint8_t>((v & gmask) >> gs),
                    static_cast<std::uint8_t>((v & rmask) >> rs));
    }
  return img;
}

int count(const cv::Mat& img, cv::Vec3b c, cv::Rect r) {
  r &= cv::Rect(0, 0, img.cols, img.rows);
  int n = 0;
  for (int y = r.y; y < r.y + r.height; ++y)
    for (int x = r.x; x < r.x + r.width; ++x) n += img.at<cv::Vec3b>(y, x) == c;
  return n;
}

// Pixels of colour c on the screen outside the legend (top-left of the window at the screen's
// origin: Xvfb runs no window manager, so the window sits at (0, 0) undecorated).
int count_outside_legend(const cv::Mat& screen, cv::Vec3b c) {
  return count(screen, c, cv::Rect(0, 0, screen.cols, screen.rows)) -
         count(screen, c, cv::Rect(0, 0, 200, 200));
}

// A virtual X server on a free display number, its screen in an XWD file.
class Xvfb {
 public:
  Xvfb(const std::string& program, const std::string& dir) {
    for (int n = 40 + static_cast<int>(getpid() % 200), tries = 0; tries < 20; ++n, ++tries) {
      const std::string socket = "/tmp/.X11-unix/X" + std::to_string(n);
      if (fs::exists(socket) || fs::exists("/tmp/.X" + std::to_string(n) + "-lock")) continue;
      fb_dir_ = dir + "/fb" + std::to_string(n);
      fs::create_directories(fb_dir_);
      server_ = std::make_unique<ChildProcess>(
          std::vector<std::string>{program, ":" + std::to_string(n), "-screen", "0", "800x600x24",
                                   "-fbdir", fb_dir_, "-nolisten", "tcp"},
          dir + "/xvfb" + std::to_string(n) + ".log");
      // Up when its socket and framebuffer exist; gone at once when the display was taken.
      for (int i = 0; i < 250 && server_->running(); ++i) {
        if (fs::exists(socket) && fs::exists(screen_file())) {
          display_ = ":" + std::to_string(n);
          return;
        }
        sleep_s(0.02);
      }
      server_.reset();
    }
  }
  // SIGTERM, so the server removes its socket and lock file (SIGKILL would leave them).
  ~Xvfb() {
    if (server_ && server_->running()) {
      server_->signal(SIGTERM);
      server_->wait(10);
    }
  }
  Xvfb(const Xvfb&) = delete;
  Xvfb& operator=(const Xvfb&) = delete;
  const std::string& display() const { return display_; }  // "" when none started
  std::string screen_file() const { return fb_dir_ + "/Xvfb_screen0"; }
  cv::Mat screenshot(std::string* why) const { return read_xwd(screen_file(), why); }

 private:
  std::unique_ptr<ChildProcess> server_;
  std::string fb_dir_, display_;
};

TEST(HeadsetWindow, ShowsTheLabelColoursAndAnswersKeysAndMouseUnderXvfb) {
  const std::string xvfb = find_program("Xvfb");
  if (xvfb.empty()) GTEST_SKIP() << "Xvfb is not installed (Debian: xvfb; scripts/setup)";
  const std::string xdotool = find_program("xdotool");
  ASSERT_FALSE(xdotool.empty()) << "xdotool is not installed (Debian: xdotool; scripts/setup)";
  const std::string dir = fresh_dir("headset_window");
  const Xvfb x(xvfb, dir);
  ASSERT_FALSE(x.display().empty())
      << "Xvfb did not start on 20 display numbers: see " << dir << "/xvfb*.log";
  const std::string display_env = "DISPLAY=" + x.display();

  const int domain = 21;
  ResultsPublisher pub(domain);
  TestSamples samples = make_test_samples(dds::realtime_ns());
  ASSERT_TRUE(publish(pub, samples));  // transient-local: the headset gets them on match
  // Under the ASan suite (scripts/test): Qt's D-Bus connection leaves one buffer of libdbus
  // unfreed at exit (1032 bytes, not instrumented code); that alone is suppressed, so a leak of
  // ours still fails the run. Harmless in the other builds.
  const std::string lsan_supp = dir + "/lsan.supp";
  std::ofstream(lsan_supp) << "leak:libdbus-1.so\n";
  const std::string lsan_env = "LSAN_OPTIONS=suppressions=" + lsan_supp;
  ChildProcess headset({ECHOSIGHT_HEADSET_PATH, "--out", dir + "/hs", "--duration", "120",
                        "--domain", std::to_string(domain), "--png-period", "0", "--window",
                        "--viewer-pose", kTestViewerPose, "--hide-probe"},
                       dir + "/headset.log", {display_env, lsan_env});

  const cv::Vec3b engine = headset::label_colour(4);
  // Polls the screen until `done` holds for it (at most timeout_s); returns the last one.
  std::string why;
  auto screen_until = [&](auto&& done, double timeout_s) {
    cv::Mat s;
    for (double t = 0; t < timeout_s && headset.running(); t += 0.2) {
      s = x.screenshot(&why);
      if (!s.empty() && done(s)) return s;
      sleep_s(0.2);
    }
    return s;
  };
  auto all_colours = [&](const cv::Mat& s) {
    for (const TestPatch& p : kTestScenePatches)
      if (count_outside_legend(s, headset::label_colour(p.label)) < 700) return false;
    return count_outside_legend(s, engine) >= 700;
  };
  const cv::Mat first = screen_until(all_colours, 60);
  ASSERT_FALSE(first.empty()) << why << slurp(dir + "/headset.log");
  imageio::imwrite(dir + "/screen_first.png", first);
  for (const TestPatch& p : kTestScenePatches)
    EXPECT_GE(count_outside_legend(first, headset::label_colour(p.label)), 700)
        << headset::label_name(p.label) << " not in the window (screen: " << dir
        << "/screen_first.png)\n"
        << slurp(dir + "/headset.log");
  EXPECT_GE(count_outside_legend(first, engine), 700) << "the completed object's measured part";
  // The legend's swatches, in the window too.
  for (std::uint32_t l : {1u, 2u, 3u, 4u, 42u})
    EXPECT_EQ(count(first, headset::label_colour(l), cv::Rect(0, 0, 200, 200)), 144)
        << headset::label_name(l);
  // Where the window is, in screen pixels: the test view maps base (x, y) to (u, v).
  EXPECT_GT(count(first, headset::label_colour(1),
                  cv::Rect(test_u(0.05) - 16, test_v(0.08) - 16, 33, 33)),
            700)
      << "body where the camera puts it";

  auto xdo = [&](const std::vector<std::string>& args) {
    std::vector<std::string> argv{xdotool};
    argv.insert(argv.end(), args.begin(), args.end());
    ChildProcess p(argv, dir + "/xdotool.log", {display_env});
    return p.wait(20);
  };
  // 'c' hides the completion layer: the engine colour leaves the window (and the legend).
  ASSERT_EQ(xdo({"mousemove", "320", "240", "key", "c"}), 0) << slurp(dir + "/xdotool.log");
  const cv::Mat no_completion = screen_until(
      [&](const cv::Mat& s) { return count(s, engine, cv::Rect(0, 0, 800, 600)) == 0; }, 20);
  ASSERT_FALSE(no_completion.empty()) << why;
  EXPECT_EQ(count(no_completion, engine, cv::Rect(0, 0, 800, 600)), 0) << "'c' toggles it off";
  EXPECT_GE(count_outside_legend(no_completion, headset::label_colour(1)), 700) << "scene stays";
  // A left drag orbits: the body patch moves on the screen.
  auto centroid = [](const cv::Mat& s, cv::Vec3b c) {
    double sx = 0, sy = 0, n = 0;
    for (int y = 0; y < s.rows; ++y)
      for (int xx = 200; xx < s.cols; ++xx)
        if (s.at<cv::Vec3b>(y, xx) == c) sx += xx, sy += y, ++n;
    return n > 0 ? cv::Point2d(sx / n, sy / n) : cv::Point2d(-1000, -1000);
  };
  const cv::Point2d before = centroid(no_completion, headset::label_colour(1));
  ASSERT_EQ(xdo({"mousemove", "320", "240", "mousedown", "1", "mousemove", "400", "240",
                 "mousemove", "420", "250", "mouseup", "1"}),
            0)
      << slurp(dir + "/xdotool.log");
  const cv::Mat turned = screen_until(
      [&](const cv::Mat& s) {
        const cv::Point2d c = centroid(s, headset::label_colour(1));
        return std::hypot(c.x - before.x, c.y - before.y) > 20;
      },
      20);
  ASSERT_FALSE(turned.empty()) << why;
  imageio::imwrite(dir + "/screen_turned.png", turned);
  const cv::Point2d after = centroid(turned, headset::label_colour(1));
  EXPECT_GT(std::hypot(after.x - before.x, after.y - before.y), 20)
      << "the drag turned the view: body centroid " << before << " -> " << after;
  // q quits: a normal end, with the run's files.
  ASSERT_EQ(xdo({"mousemove", "320", "240", "key", "q"}), 0) << slurp(dir + "/xdotool.log");
  EXPECT_EQ(headset.wait(30), 0) << slurp(dir + "/headset.log");
  const std::string lat = slurp(dir + "/hs/latency.json");
  EXPECT_EQ(json_number(lat, "received", "segmentation"), 1) << lat;
  EXPECT_EQ(json_number(lat, "received", "completed_objects"), 1) << lat;
  EXPECT_TRUE(fs::exists(dir + "/hs/view_0000.png"));
}

}  // namespace headset_window_test

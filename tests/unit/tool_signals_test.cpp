// Interruptible everywhere (issue #27, item 3): SIGTERM ends every program of the project in the
// middle of a long job (dataset generation, training, evaluation, the accuracy benchmark, the
// simulators, the headset, the soak harness; echosightd's own cases are in DaemonCli). Each job
// here runs for minutes; the signal comes after 1 s, and the program must be gone within 10 s
// (on this machine: 0.02 - 0.07 s, the soak 0.5 s as it stops its rig; docs/reliability.md).
// The bound only tells "acted on the signal" from "ran on": no speed is measured. The exit
// status says how: 143 is the default action (no handler, nothing to flush), 0 / 130 a
// program that stops cleanly. Plain suite only: it starts the tools (scripts/test).
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <string>

#include "tests/unit/shell.h"

namespace tool_signals_test {
namespace {

namespace fs = std::filesystem;

const std::string kBuild = fs::path(ECHOSIGHTD_PATH).parent_path().string();
const std::string kSource = ECHOSIGHT_SOURCE_DIR;

std::string run(const std::string& cmd) { return echosight::test::run_shell(cmd).output; }

struct Case {
  const char* name;
  std::string command;  // run from a fresh folder, the working directory
  int status;           // expected exit status after SIGTERM
};

// Starts the command, sends SIGTERM after 1 s, and reports how it ended. A program that
// handles SIGTERM (expected status not 143) gets it only once its handler is in place
// (SIGTERM's bit, 0x4000, in SigCgt of one of its threads' /proc status, or in SigBlk for a
// thread that takes its signals with sigwait; up to 120 s): its start-up (building a
// simulation, say) can take longer than a second on a loaded machine, and a signal that came
// before the handler would end it by the default action (143), which says nothing about the
// program. Counted events, not a time bound: the 1 s only puts the signal mid-job.
std::string terminate_after_a_second(const Case& c, const std::string& dir) {
  const std::string wait_for_handler =
      c.status == 143 ? std::string()
                      : "for i in $(seq 12000); do m=$(cat /proc/$pid/task/*/status 2>/dev/null | "
                        "awk '/^Sig(Cgt|Blk):/{printf \"0x%s|\", $2}'); [ -n \"$m\" ] || break; "
                        "[ $(( (${m}0) & 0x4000 )) -ne 0 ] && break; sleep 0.01; done; ";
  return run("cd " + dir + " && (" + c.command + " > tool.log 2>&1 & pid=$!; sleep 1; " +
             wait_for_handler +
             "kill -0 $pid 2>/dev/null || echo ended-before-the-signal; kill -TERM $pid; " +
             "for i in $(seq 1000); do kill -0 $pid 2>/dev/null || break; sleep 0.01; done; " +
             "kill -0 $pid 2>/dev/null && { echo still-running-10s-after-SIGTERM; " +
             "kill -KILL $pid; }; wait $pid; echo rc=$?; tail -n 5 tool.log)");
}

}  // namespace

TEST(ToolSignals, SigtermEndsEveryToolInTheMiddleOfALongJob) {
  const std::string root = testing::TempDir() + "/tool_signals";
  fs::remove_all(root);
  fs::create_directories(root);
  // A small dataset for the trainer (seconds), made before the clock starts.
  const std::string small = root + "/small_seg";
  ASSERT_NE(run(kBuild + "/inference/echosight-seg-dataset --count 6 --points 256 --out " + small +
                " > /dev/null 2>&1; echo rc=$?")
                .find("rc=0"),
            std::string::npos);
  ::mkfifo((root + "/video.y4m").c_str(), 0600);
  const std::string inf = kBuild + "/inference/";
  const Case cases[] = {
      {"seg_dataset", inf + "echosight-seg-dataset --count 100000 --out ds", 143},
      {"completion_dataset", inf + "echosight-completion-dataset --count 100000 --out ds", 143},
      {"train_seg", inf + "echosight-train-seg --data " + small + " --epochs 100000 --out tr", 143},
      {"eval_seg",
       inf + "echosight-eval-seg --weights " + kSource +
           "/inference/weights/pointnet_seg_cpu.esw --count 1000 --out ev",
       143},
      {"eval_completion", inf + "echosight-eval-completion --baselines-only --count 1000 --out ev",
       143},
      {"accuracy", kBuild + "/echosight-accuracy --all --out acc", 143},
      {"temporal_calib", kBuild + "/echosight-temporal-calib --sim", 143},
      {"calibrate", kBuild + "/echosight-calibrate", 143},
      // Past its start-up, on a FIFO nobody reads: its loop sees the signal, 0 after a summary.
      {"sim_video", "sleep 0; " + kBuild + "/echosight-sim-video --out " + root + "/video.y4m", 0},
      {"ur_sim", kBuild + "/echosight-ur-sim --port 0", 0},
      {"headset", kBuild + "/echosight-headset --duration 1000 --out hs", 0},
      // In its 10 s cyclictest before the rig starts: 130, stopped by a signal.
      {"soak",
       kBuild + "/tests/hil/echosight-hil-soak --build " + kBuild + " --source " + kSource +
           " --duration 300 --out soak",
       130},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const std::string dir = root + "/" + c.name;
    fs::create_directories(dir);
    const std::string out = terminate_after_a_second(c, dir);
    EXPECT_EQ(out.find("ended-before-the-signal"), std::string::npos)
        << "the job ended by itself: the case proves nothing\n"
        << out;
    EXPECT_EQ(out.find("still-running"), std::string::npos) << out;
    EXPECT_NE(out.find("rc=" + std::to_string(c.status) + "\n"), std::string::npos) << out;
  }
  fs::remove_all(root);
}

}  // namespace tool_signals_test

#pragma once
// Shared by the bench binaries: command-line options every one of them takes (--out DIR,
// --core N), pinning to one core, the machine description, and the per-comparison JSON file
// (the convention of bench/README.md: DIR/<name>.json with name, unit, better, ours, anchors,
// machine; plus optional description, targets and details that bench/report.md shows).
#include <string>
#include <utility>
#include <vector>

namespace echosight::bench {

struct BenchArgs {
  std::string out_dir;  // empty: print only, write no JSON
  int core = -1;        // -1: the highest-numbered CPU this process may run on
  bool help = false;
};

// Takes --out DIR / --out=DIR, --core N / --core=N and --help out of argv (so the rest can go
// to benchmark::Initialize). Exits with status 2 on a malformed value.
BenchArgs parse_bench_args(int* argc, char** argv);
// The usage lines of the options above, for --help texts.
const char* common_usage();

// Pins the calling thread (and so threads it starts later) to one CPU with sched_setaffinity.
// core < 0 picks the highest-numbered allowed CPU. Returns the CPU, or -1 (with a warning on
// stderr) when the call is refused.
int pin_to_one_core(int core);

struct Machine {
  std::string cpu;     // /proc/cpuinfo model name
  int cores = 0;       // online CPUs
  std::string kernel;  // uname -r
  std::string compiler;
  std::string build_type;
  double load_average_1m = 0;  // when the comparison was written (others' load skews timings)
};
Machine machine();

// A target from the issue. anchor empty: an absolute bound on ours (>= value when better is
// "higher", <= value when "lower"); else a bound on the speed-up over that anchor (>= value).
struct Target {
  std::string text;  // as the issue states it
  std::string anchor;
  double value = 0;
};

struct Comparison {
  std::string name;    // file name stem: [a-z0-9_]
  std::string unit;    // e.g. "frames/s", "points/s", "ms"
  std::string better;  // "higher" or "lower"
  double ours = 0;
  std::vector<std::pair<std::string, double>> anchors;  // measured in the same run
  std::string description;
  std::vector<Target> targets;
  // Extra facts about the measurement: key -> JSON value text (a number, or a quoted string
  // made with json_string()).
  std::vector<std::pair<std::string, std::string>> details;
};

inline Comparison make_comparison(std::string name, std::string unit, std::string better,
                                  double ours) {
  Comparison c;
  c.name = std::move(name);
  c.unit = std::move(unit);
  c.better = std::move(better);
  c.ours = ours;
  return c;
}

std::string json_string(const std::string& s);  // quoted and escaped
std::string json_number(double v);              // null for NaN / inf

// Writes dir/<c.name>.json (creating dir) and prints a one-line summary on stdout. Throws
// std::runtime_error when the file cannot be written.
void write_comparison(const std::string& dir, const Comparison& c);

}  // namespace echosight::bench

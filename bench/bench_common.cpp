#include "bench/bench_common.h"

#include <sched.h>
#include <sys/utsname.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>

#ifndef ECHOSIGHT_BUILD_TYPE
#define ECHOSIGHT_BUILD_TYPE "unknown"
#endif

namespace echosight::bench {

namespace {

// Matches "--name VALUE" or "--name=VALUE" at argv[*i]; on a match stores VALUE and advances *i
// past what it consumed.
bool take_option(const char* name, int argc, char** argv, int* i, std::string* value) {
  const std::size_t n = std::strlen(name);
  const char* a = argv[*i];
  if (std::strncmp(a, name, n) != 0) return false;
  if (a[n] == '=') {
    *value = a + n + 1;
    *i += 1;
    return true;
  }
  if (a[n] != '\0') return false;
  if (*i + 1 >= argc) {
    std::fprintf(stderr, "%s needs a value\n", name);
    std::exit(2);
  }
  *value = argv[*i + 1];
  *i += 2;
  return true;
}

}  // namespace

const char* common_usage() {
  return "  --out DIR    write DIR/<comparison>.json for each comparison (created if missing)\n"
         "  --core N     pin to CPU N (default: the highest-numbered CPU allowed)\n"
         "  --help       this text (followed by Google Benchmark's flags where it is used)\n";
}

BenchArgs parse_bench_args(int* argc, char** argv) {
  BenchArgs a;
  int out = 1;
  for (int i = 1; i < *argc;) {
    std::string v;
    if (take_option("--out", *argc, argv, &i, &v)) {
      a.out_dir = v;
    } else if (take_option("--core", *argc, argv, &i, &v)) {
      char* end = nullptr;
      const long c = std::strtol(v.c_str(), &end, 10);
      if (end == v.c_str() || *end != '\0' || c < 0 || c > 4095) {
        std::fprintf(stderr, "--core: expected a CPU number, got \"%s\"\n", v.c_str());
        std::exit(2);
      }
      a.core = static_cast<int>(c);
    } else {
      if (std::strcmp(argv[i], "--help") == 0 || std::strcmp(argv[i], "-h") == 0) a.help = true;
      argv[out++] = argv[i++];
    }
  }
  *argc = out;
  argv[out] = nullptr;
  return a;
}

int pin_to_one_core(int core) {
  cpu_set_t allowed;
  CPU_ZERO(&allowed);
  if (sched_getaffinity(0, sizeof allowed, &allowed) != 0) {
    std::fprintf(stderr, "bench: warning: sched_getaffinity: %s; not pinned\n",
                 std::strerror(errno));
    return -1;
  }
  if (core < 0) {
    for (int c = CPU_SETSIZE - 1; c >= 0; --c)
      if (CPU_ISSET(c, &allowed)) {
        core = c;
        break;
      }
  }
  if (core < 0 || core >= CPU_SETSIZE || !CPU_ISSET(core, &allowed)) {
    std::fprintf(stderr, "bench: warning: CPU %d is not available to this process; not pinned\n",
                 core);
    return -1;
  }
  cpu_set_t one;
  CPU_ZERO(&one);
  CPU_SET(core, &one);
  if (sched_setaffinity(0, sizeof one, &one) != 0) {
    std::fprintf(stderr, "bench: warning: sched_setaffinity(CPU %d): %s; not pinned\n", core,
                 std::strerror(errno));
    return -1;
  }
  return core;
}

Machine machine() {
  Machine m;
  std::ifstream cpuinfo("/proc/cpuinfo");
  for (std::string line; std::getline(cpuinfo, line);) {
    if (line.rfind("model name", 0) == 0) {
      const auto colon = line.find(':');
      if (colon != std::string::npos) {
        m.cpu = line.substr(colon + 1);
        m.cpu.erase(0, m.cpu.find_first_not_of(" \t"));
      }
      break;
    }
  }
  if (m.cpu.empty()) m.cpu = "unknown";
  m.cores = static_cast<int>(std::thread::hardware_concurrency());
  utsname u{};
  m.kernel = uname(&u) == 0 ? u.release : "unknown";
#if defined(__clang__)
  m.compiler = std::string("clang ") + __clang_version__;
#elif defined(__GNUC__)
  m.compiler = std::string("gcc ") + __VERSION__;
#else
  m.compiler = "unknown";
#endif
  m.build_type = ECHOSIGHT_BUILD_TYPE;
  double load[1] = {0};
  m.load_average_1m = getloadavg(load, 1) == 1 ? load[0] : -1;
  return m;
}

std::string json_string(const std::string& s) {
  std::string o = "\"";
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    switch (c) {
      case '"':
        o += "\\\"";
        break;
      case '\\':
        o += "\\\\";
        break;
      case '\n':
        o += "\\n";
        break;
      case '\t':
        o += "\\t";
        break;
      case '\r':
        o += "\\r";
        break;
      default:
        if (c < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          o += buf;
        } else {
          o += ch;
        }
    }
  }
  return o + "\"";
}

std::string json_number(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

void write_comparison(const std::string& dir, const Comparison& c) {
  std::printf("comparison %-36s ours %s %s", c.name.c_str(), json_number(c.ours).c_str(),
              c.unit.c_str());
  for (const auto& [name, v] : c.anchors) {
    const double speedup = c.better == "lower" ? v / c.ours : c.ours / v;
    std::printf(" | %s %s (x%.2f)", name.c_str(), json_number(v).c_str(), speedup);
  }
  std::printf("\n");
  if (dir.empty()) return;

  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw std::runtime_error("--out " + dir + ": " + ec.message());
  const Machine m = machine();
  std::ostringstream j;
  j << "{\n  \"name\": " << json_string(c.name) << ",\n  \"unit\": " << json_string(c.unit)
    << ",\n  \"better\": " << json_string(c.better) << ",\n  \"ours\": " << json_number(c.ours)
    << ",\n  \"anchors\": {";
  for (std::size_t i = 0; i < c.anchors.size(); ++i)
    j << (i ? ", " : "") << json_string(c.anchors[i].first) << ": "
      << json_number(c.anchors[i].second);
  j << "},\n  \"machine\": {\"cpu\": " << json_string(m.cpu) << ", \"cores\": " << m.cores
    << ", \"kernel\": " << json_string(m.kernel) << ", \"compiler\": " << json_string(m.compiler)
    << ", \"build_type\": " << json_string(m.build_type)
    << ", \"load_average_1m\": " << json_number(m.load_average_1m) << "}";
  if (!c.description.empty()) j << ",\n  \"description\": " << json_string(c.description);
  j << ",\n  \"targets\": [";
  for (std::size_t i = 0; i < c.targets.size(); ++i) {
    const Target& t = c.targets[i];
    j << (i ? ", " : "") << "{\"text\": " << json_string(t.text);
    if (!t.anchor.empty()) j << ", \"anchor\": " << json_string(t.anchor);
    j << ", \"value\": " << json_number(t.value) << "}";
  }
  j << "],\n  \"details\": {";
  for (std::size_t i = 0; i < c.details.size(); ++i)
    j << (i ? ", " : "") << json_string(c.details[i].first) << ": " << c.details[i].second;
  j << "}\n}\n";

  const std::string path = (std::filesystem::path(dir) / (c.name + ".json")).string();
  std::ofstream f(path);
  f << j.str();
  f.close();
  if (!f) throw std::runtime_error("cannot write " + path);
}

}  // namespace echosight::bench

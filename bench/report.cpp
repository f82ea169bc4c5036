// echosight_bench_report DIR: reads every DIR/*.json comparison (bench/README.md) and writes
// DIR/report.md: one table row per comparison with ours, each anchor and the speed-up over it,
// and the targets with met / not met.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace {

// A minimal JSON reader: enough for the files the bench writes (objects, arrays, strings,
// numbers, true / false / null).
struct Json {
  enum class Type { kNull, kBool, kNumber, kString, kArray, kObject } type = Type::kNull;
  bool b = false;
  double num = 0;
  std::string str;
  std::vector<Json> arr;
  std::vector<std::pair<std::string, Json>> obj;  // in file order

  const Json* get(const std::string& key) const {
    for (const auto& [k, v] : obj)
      if (k == key) return &v;
    return nullptr;
  }
  std::string string_or(const std::string& key, const std::string& dflt) const {
    const Json* v = get(key);
    return v && v->type == Type::kString ? v->str : dflt;
  }
  double number_or(const std::string& key, double dflt) const {
    const Json* v = get(key);
    return v && v->type == Type::kNumber ? v->num : dflt;
  }
};

class Parser {
 public:
  explicit Parser(std::string s) : s_(std::move(s)) {}
  Json parse() {
    Json v = value();
    ws();
    if (i_ != s_.size()) fail("trailing characters");
    return v;
  }

 private:
  [[noreturn]] void fail(const char* what) {
    throw std::runtime_error(std::string(what) + " at offset " + std::to_string(i_));
  }
  void ws() {
    while (i_ < s_.size() && (s_[i_] == ' ' || s_[i_] == '\n' || s_[i_] == '\t' || s_[i_] == '\r'))
      ++i_;
  }
  bool eat(char c) {
    ws();
    if (i_ < s_.size() && s_[i_] == c) {
      ++i_;
      return true;
    }
    return false;
  }
  void expect(char c) {
    if (!eat(c)) fail((std::string("expected '") + c + "'").c_str());
  }
  bool word(const char* w) {
    const std::size_t n = std::char_traits<char>::length(w);
    if (s_.compare(i_, n, w) == 0) {
      i_ += n;
      return true;
    }
    return false;
  }
  std::string string() {
    expect('"');
    std::string o;
    while (i_ < s_.size() && s_[i_] != '"') {
      char c = s_[i_++];
      if (c == '\\') {
        if (i_ >= s_.size()) fail("bad escape");
        c = s_[i_++];
        switch (c) {
          case 'n':
            o += '\n';
            break;
          case 't':
            o += '\t';
            break;
          case 'r':
            o += '\r';
            break;
          case 'b':
            o += '\b';
            break;
          case 'f':
            o += '\f';
            break;
          case 'u': {
            if (i_ + 4 > s_.size()) fail("bad \\u escape");
            const unsigned cp = static_cast<unsigned>(std::stoul(s_.substr(i_, 4), nullptr, 16));
            i_ += 4;
            if (cp < 0x80) {
              o += static_cast<char>(cp);
            } else if (cp < 0x800) {
              o += static_cast<char>(0xc0 | (cp >> 6));
              o += static_cast<char>(0x80 | (cp & 0x3f));
            } else {
              o += static_cast<char>(0xe0 | (cp >> 12));
              o += static_cast<char>(0x80 | ((cp >> 6) & 0x3f));
              o += static_cast<char>(0x80 | (cp & 0x3f));
            }
            break;
          }
          default:
            o += c;
        }
      } else {
        o += c;
      }
    }
    if (i_ >= s_.size()) fail("unterminated string");
    ++i_;
    return o;
  }
  Json value() {
    ws();
    if (i_ >= s_.size()) fail("unexpected end");
    Json v;
    const char c = s_[i_];
    if (c == '{') {
      ++i_;
      v.type = Json::Type::kObject;
      if (eat('}')) return v;
      do {
        ws();
        std::string k = string();
        expect(':');
        v.obj.emplace_back(std::move(k), value());
      } while (eat(','));
      expect('}');
    } else if (c == '[') {
      ++i_;
      v.type = Json::Type::kArray;
      if (eat(']')) return v;
      do v.arr.push_back(value());
      while (eat(','));
      expect(']');
    } else if (c == '"') {
      v.type = Json::Type::kString;
      v.str = string();
    } else if (word("true")) {
      v.type = Json::Type::kBool;
      v.b = true;
    } else if (word("false")) {
      v.type = Json::Type::kBool;
    } else if (word("null")) {
      v.type = Json::Type::kNull;
    } else {
      std::size_t used = 0;
      try {
        v.num = std::stod(s_.substr(i_, 64), &used);
      } catch (const std::exception&) {
        fail("bad value");
      }
      v.type = Json::Type::kNumber;
      i_ += used;
    }
    return v;
  }
  std::string s_;
  std::size_t i_ = 0;
};

std::string fmt(double v) {
  if (!std::isfinite(v)) return "n/a";
  char buf[64];
  const double a = std::fabs(v);
  if (a < 1e6 && v == std::floor(v))
    std::snprintf(buf, sizeof buf, "%.0f", v);
  else if (a >= 1e6)
    std::snprintf(buf, sizeof buf, "%.3g", v);
  else if (a >= 100)
    std::snprintf(buf, sizeof buf, "%.0f", v);
  else if (a >= 1)
    std::snprintf(buf, sizeof buf, "%.2f", v);
  else
    std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

// Speed-up of ours over an anchor: > 1 means ours is better, whichever direction is better.
double speedup(const Json& c, double anchor) {
  const double ours = c.number_or("ours", NAN);
  return c.string_or("better", "higher") == "lower" ? anchor / ours : ours / anchor;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2 || std::string(argv[1]) == "--help") {
    std::fprintf(stderr,
                 "usage: echosight_bench_report DIR   (reads DIR/*.json, writes DIR/report.md)\n");
    return argc == 2 ? 0 : 2;
  }
  const std::filesystem::path dir = argv[1];
  std::vector<std::filesystem::path> files;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec))
    if (e.path().extension() == ".json") files.push_back(e.path());
  if (ec) {
    std::fprintf(stderr, "echosight_bench_report: %s: %s\n", dir.c_str(), ec.message().c_str());
    return 2;
  }
  std::sort(files.begin(), files.end());

  std::vector<Json> comps;
  for (const auto& f : files) {
    std::ifstream in(f);
    std::stringstream ss;
    ss << in.rdbuf();
    try {
      Json j = Parser(ss.str()).parse();
      if (j.type != Json::Type::kObject || !j.get("name") || !j.get("ours")) continue;
      comps.push_back(std::move(j));
    } catch (const std::exception& e) {
      std::fprintf(stderr, "echosight_bench_report: %s: %s (skipped)\n", f.c_str(), e.what());
    }
  }

  std::ostringstream md;
  md << "# echosight benchmark report\n\n";
  std::map<std::string, int> machines;
  for (const Json& c : comps)
    if (const Json* m = c.get("machine")) {
      std::ostringstream line;
      line << m->string_or("cpu", "?") << ", " << static_cast<int>(m->number_or("cores", 0))
           << " cores, kernel " << m->string_or("kernel", "?") << ", "
           << m->string_or("compiler", "?") << ", build " << m->string_or("build_type", "?");
      ++machines[line.str()];
    }
  for (const auto& [m, n] : machines) md << "Machine: " << m << "\n\n";
  md << "Anchors are measured in the same run as ours. **Speed-up** = ours / anchor for "
        "higher-is-better units and anchor / ours for lower-is-better units, so above 1 always "
        "means ours is better. Targets are the issue's; they are reported, not asserted.\n\n";
  md << "| comparison | unit | better | ours | anchors (value, speed-up) | target | met |\n";
  md << "|---|---|---|---|---|---|---|\n";
  int met = 0, missed = 0;
  for (const Json& c : comps) {
    const double ours = c.number_or("ours", NAN);
    std::string anchors;
    if (const Json* a = c.get("anchors"))
      for (const auto& [name, v] : a->obj) {
        if (!anchors.empty()) anchors += "<br>";
        anchors += name + ": " + fmt(v.num) + " (x" + fmt(speedup(c, v.num)) + ")";
      }
    if (anchors.empty()) anchors = "-";
    std::string targets, verdict;
    if (const Json* ts = c.get("targets"))
      for (const Json& t : ts->arr) {
        const std::string anchor = t.string_or("anchor", "");
        const double value = t.number_or("value", NAN);
        bool ok = false;
        std::string what;
        if (anchor.empty()) {
          const bool lower = c.string_or("better", "higher") == "lower";
          ok = lower ? ours <= value : ours >= value;
          what = std::string(lower ? "<= " : ">= ") + fmt(value) + " " + c.string_or("unit", "");
        } else {
          const Json* a = c.get("anchors") ? c.get("anchors")->get(anchor) : nullptr;
          const double s = a ? speedup(c, a->num) : NAN;
          ok = std::isfinite(s) && s >= value;
          what = ">= x" + fmt(value) + " " + anchor;
        }
        (ok ? met : missed)++;
        if (!targets.empty()) {
          targets += "<br>";
          verdict += "<br>";
        }
        targets += what;
        verdict += ok ? "met" : "**not met**";
      }
    if (targets.empty()) targets = verdict = "-";
    md << "| " << c.string_or("name", "?") << " | " << c.string_or("unit", "") << " | "
       << c.string_or("better", "") << " | " << fmt(ours) << " | " << anchors << " | " << targets
       << " | " << verdict << " |\n";
  }
  md << "\n"
     << comps.size() << " comparisons; targets met: " << met << ", not met: " << missed << ".\n\n";
  md << "## Details\n\n";
  for (const Json& c : comps) {
    md << "- **" << c.string_or("name", "?") << "**: " << c.string_or("description", "") << "\n";
    if (const Json* d = c.get("details")) {
      std::string line;
      if (const Json* m = c.get("machine"); m && m->get("load_average_1m"))
        line = "load_average_1m " + fmt(m->number_or("load_average_1m", NAN));
      for (const auto& [k, v] : d->obj) {
        std::string val;
        switch (v.type) {
          case Json::Type::kNumber:
            val = fmt(v.num);
            break;
          case Json::Type::kString:
            val = v.str;
            break;
          case Json::Type::kBool:
            val = v.b ? "true" : "false";
            break;
          case Json::Type::kArray: {
            for (const Json& e : v.arr)
              val +=
                  (val.empty() ? "" : "; ") + (e.type == Json::Type::kNumber ? fmt(e.num) : e.str);
            val = "[" + val + "]";
            break;
          }
          default:
            val = "null";
        }
        line += (line.empty() ? "" : ", ") + k + " " + val;
      }
      if (!line.empty()) md << "  " << line << "\n";
    }
  }

  const std::filesystem::path out = dir / "report.md";
  std::ofstream f(out);
  f << md.str();
  f.close();
  if (!f) {
    std::fprintf(stderr, "echosight_bench_report: cannot write %s\n", out.c_str());
    return 1;
  }
  std::printf("%s", md.str().c_str());
  return 0;
}

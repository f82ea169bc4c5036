#include "inference/completion/mvpcc_spec.h"

#include <charconv>
#include <sstream>

namespace echosight::completion {

std::string MvpccSpec::architecture() const {
  return "mvpcc_v1 size=" + std::to_string(size) + " base=" + std::to_string(base) +
         " depth=" + std::to_string(depth) + " views=" + std::to_string(views);
}

bool MvpccSpec::parse(const std::string& a, MvpccSpec* out, std::string* error) {
  std::stringstream ss(a);
  std::string tag;
  ss >> tag;
  if (tag != "mvpcc_v1") {
    *error = "architecture '" + a + "' is not mvpcc_v1";
    return false;
  }
  MvpccSpec s;
  struct Key {
    const char* name;
    int* value;
    bool seen;
  } keys[] = {{"size", &s.size, false},
              {"base", &s.base, false},
              {"depth", &s.depth, false},
              {"views", &s.views, false}};
  for (std::string kv; ss >> kv;) {
    const auto eq = kv.find('=');
    const std::string k = kv.substr(0, eq), v = eq == std::string::npos ? "" : kv.substr(eq + 1);
    Key* key = nullptr;
    for (Key& c : keys)
      if (k == c.name) key = &c;
    if (!key) {
      *error = "architecture '" + a + "' has unknown key '" + k + "'";
      return false;
    }
    if (key->seen) {
      *error = "architecture '" + a + "' repeats key '" + k + "'";
      return false;
    }
    const auto [p, ec] = std::from_chars(v.data(), v.data() + v.size(), *key->value);
    if (ec != std::errc() || p != v.data() + v.size() || *key->value <= 0 || *key->value > 65536) {
      *error = "architecture key '" + k + "' has bad value '" + v + "'";
      return false;
    }
    key->seen = true;
  }
  for (const Key& c : keys)
    if (!c.seen) {
      *error = "architecture '" + a + "' lacks key '" + c.name + "'";
      return false;
    }
  if (const std::string bad = s.check(); !bad.empty()) {
    *error = "architecture '" + a + "': " + bad;
    return false;
  }
  *out = s;
  return true;
}

std::string MvpccSpec::check() const {
  if (depth < 1 || depth > 8 || base < 1 || views < 1) return "depth 1..8, base and views > 0";
  if (size % (1 << depth) != 0 || size / (1 << depth) < 2)
    return "size " + std::to_string(size) + " is not a multiple of 2^depth with a bottleneck >= 2";
  return "";
}

}  // namespace echosight::completion

#include "inference/pointnet_spec.h"

#include <charconv>
#include <sstream>

namespace echosight::seg {

namespace {
std::string join(const std::vector<int>& v) {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? "," : "") + std::to_string(v[i]);
  return s;
}
bool parse_list(const std::string& s, std::vector<int>* out) {
  out->clear();
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, ',');) {
    int v = 0;
    const auto [p, ec] = std::from_chars(item.data(), item.data() + item.size(), v);
    if (ec != std::errc() || p != item.data() + item.size() || v <= 0 || v > 65536) return false;
    out->push_back(v);
  }
  return !out->empty();
}
constexpr const char* kTag = "pointnet_seg_v1";
}  // namespace

PointNetSpec PointNetSpec::paper(int classes) {
  PointNetSpec s;
  s.classes = classes;
  return s;
}

PointNetSpec PointNetSpec::cpu(int classes) {
  PointNetSpec s;
  s.classes = classes;
  s.tnet_conv = {32, 64, 512};
  s.tnet_fc = {256, 128};
  s.mlp1 = {32, 32};
  s.mlp2 = {32, 64, 512};
  s.head = {256, 128, 64};
  s.skip = 2;
  return s;
}

std::vector<DenseLayer> PointNetSpec::layers() const {
  std::vector<DenseLayer> l;
  int in = 3;
  for (std::size_t i = 0; i < tnet_conv.size(); ++i, in = l.back().out)
    l.push_back({"tnet.conv" + std::to_string(i), in, tnet_conv[i], true});
  for (std::size_t i = 0; i < tnet_fc.size(); ++i, in = l.back().out)
    l.push_back({"tnet.fc" + std::to_string(i), in, tnet_fc[i], true});
  l.push_back({"tnet.out", in, 9, false});
  in = 3;
  for (std::size_t i = 0; i < mlp1.size(); ++i, in = l.back().out)
    l.push_back({"mlp1." + std::to_string(i), in, mlp1[i], true});
  for (std::size_t i = 0; i < mlp2.size(); ++i, in = l.back().out)
    l.push_back({"mlp2." + std::to_string(i), in, mlp2[i], true});
  in = local_width() + global_width();
  for (std::size_t i = 0; i < head.size(); ++i, in = l.back().out)
    l.push_back({"head." + std::to_string(i), in, head[i], true});
  l.push_back({"head.out", in, classes, false});
  return l;
}

std::string PointNetSpec::architecture() const {
  return std::string(kTag) + " classes=" + std::to_string(classes) +
         " tnet_conv=" + join(tnet_conv) + " tnet_fc=" + join(tnet_fc) + " mlp1=" + join(mlp1) +
         " mlp2=" + join(mlp2) + " head=" + join(head) +
         (skip > 0 ? " skip=" + std::to_string(skip) : std::string());
}

std::optional<PointNetSpec> PointNetSpec::parse(const std::string& a, std::string* error) {
  std::stringstream ss(a);
  std::string tag;
  ss >> tag;
  if (tag != kTag) {
    *error = "architecture '" + a + "' is not " + kTag;
    return std::nullopt;
  }
  PointNetSpec s;
  int seen = 0;
  for (std::string kv; ss >> kv;) {
    const auto eq = kv.find('=');
    const std::string k = kv.substr(0, eq), v = eq == std::string::npos ? "" : kv.substr(eq + 1);
    if (k == "skip") {
      const auto [p, ec] = std::from_chars(v.data(), v.data() + v.size(), s.skip);
      if (ec != std::errc() || p != v.data() + v.size() || s.skip < 0) {
        *error = "architecture key 'skip' has bad value '" + v + "'";
        return std::nullopt;
      }
      continue;  // optional: not counted in `seen`
    }
    std::vector<int> list;
    if (!parse_list(v, &list)) {
      *error = "architecture key '" + k + "' has bad value '" + v + "'";
      return std::nullopt;
    }
    if (k == "classes" && list.size() == 1)
      s.classes = list[0];
    else if (k == "tnet_conv")
      s.tnet_conv = list;
    else if (k == "tnet_fc")
      s.tnet_fc = list;
    else if (k == "mlp1")
      s.mlp1 = list;
    else if (k == "mlp2")
      s.mlp2 = list;
    else if (k == "head")
      s.head = list;
    else {
      *error = "architecture has unknown key '" + k + "'";
      return std::nullopt;
    }
    ++seen;
  }
  if (seen != 6) {
    *error =
        "architecture '" + a + "' lacks keys (needs classes, tnet_conv, tnet_fc, mlp1, mlp2, head)";
    return std::nullopt;
  }
  if (s.skip >= static_cast<int>(s.mlp2.size())) {
    *error = "architecture key 'skip' is " + std::to_string(s.skip) + ", not less than mlp2's " +
             std::to_string(s.mlp2.size()) + " layers (the last one is the global feature)";
    return std::nullopt;
  }
  return s;
}

}  // namespace echosight::seg

#include "pipeline/config/config_reader.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace echosight {
namespace {

std::string type_name(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::table:
      return "a table";
    case toml::node_type::array:
      return "an array";
    case toml::node_type::string:
      return "a string";
    case toml::node_type::integer:
      return "an integer";
    case toml::node_type::floating_point:
      return "a number";
    case toml::node_type::boolean:
      return "a boolean";
    default:
      return "a date/time";
  }
}

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> d(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) d[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t prev = d[0];
    d[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t cur = d[j];
      d[j] = std::min({d[j] + 1, d[j - 1] + 1, prev + (a[i - 1] == b[j - 1] ? 0 : 1)});
      prev = cur;
    }
  }
  return d[b.size()];
}

void collect_leaves(const toml::table& t, const std::string& prefix,
                    std::vector<std::string>* out) {
  for (const auto& [k, v] : t) {
    const std::string key =
        prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str());
    if (const toml::table* sub = v.as_table())
      collect_leaves(*sub, key, out);
    else
      out->push_back(key);
  }
}

}  // namespace

const toml::node* ConfigReader::find(const std::string& key) const {
  return root_.at_path(key).node();
}

std::string ConfigReader::where(const std::string& key) const {
  std::ostringstream s;
  s << file_;
  if (const toml::node* n = find(key)) {
    if (n->source().begin.line > 0) s << ":" << n->source().begin.line;
  }
  s << ": " << key;
  return s.str();
}

bool ConfigReader::has(const std::string& key) const { return find(key) != nullptr; }

void ConfigReader::error(const std::string& key, const std::string& why) {
  errors_.push_back(where(key) + ": " + why);
}

void ConfigReader::get(const std::string& key, double* out, double lo, double hi) {
  known_.insert(key);
  const toml::node* n = find(key);
  if (!n) return;
  std::optional<double> v;
  if (n->is_floating_point())
    v = n->as_floating_point()->get();
  else if (n->is_integer())
    v = static_cast<double>(n->as_integer()->get());
  if (!v) return error(key, "expected a number, got " + type_name(*n));
  if (!std::isfinite(*v) || *v < lo || *v > hi) {
    std::ostringstream s;
    s << "expected a number in [" << lo << ", " << hi << "], got " << *v;
    return error(key, s.str());
  }
  *out = *v;
}

void ConfigReader::get(const std::string& key, long long* out, long long lo, long long hi) {
  known_.insert(key);
  const toml::node* n = find(key);
  if (!n) return;
  if (!n->is_integer()) return error(key, "expected an integer, got " + type_name(*n));
  const long long v = n->as_integer()->get();
  if (v < lo || v > hi) {
    std::ostringstream s;
    s << "expected an integer in [" << lo << ", " << hi << "], got " << v;
    return error(key, s.str());
  }
  *out = v;
}

void ConfigReader::get(const std::string& key, int* out, long long lo, long long hi) {
  long long v = *out;
  get(key, &v, lo, hi);
  *out = static_cast<int>(v);
}

void ConfigReader::get(const std::string& key, bool* out) {
  known_.insert(key);
  const toml::node* n = find(key);
  if (!n) return;
  if (!n->is_boolean()) return error(key, "expected true or false, got " + type_name(*n));
  *out = n->as_boolean()->get();
}

void ConfigReader::get(const std::string& key, std::string* out,
                       const std::vector<std::string>& allowed) {
  known_.insert(key);
  const toml::node* n = find(key);
  if (!n) return;
  if (!n->is_string()) return error(key, "expected a string, got " + type_name(*n));
  const std::string v = n->as_string()->get();
  if (!allowed.empty() && std::find(allowed.begin(), allowed.end(), v) == allowed.end()) {
    std::string list;
    for (const auto& a : allowed) list += (list.empty() ? "\"" : ", \"") + a + "\"";
    return error(key, "\"" + v + "\" is not one of " + list);
  }
  *out = v;
}

bool ConfigReader::get_array(const std::string& key, double* out, int n) {
  known_.insert(key);
  const toml::node* node = find(key);
  if (!node) return false;
  const toml::array* a = node->as_array();
  if (!a || static_cast<int>(a->size()) != n) {
    error(key, "expected an array of " + std::to_string(n) + " numbers");
    return false;
  }
  double tmp[16];
  for (int i = 0; i < n; ++i) {
    const toml::node& e = *a->get(static_cast<std::size_t>(i));
    if (e.is_floating_point())
      tmp[i] = e.as_floating_point()->get();
    else if (e.is_integer())
      tmp[i] = static_cast<double>(e.as_integer()->get());
    else {
      error(key, "element " + std::to_string(i) + " is " + type_name(e) + ", expected a number");
      return false;
    }
    if (!std::isfinite(tmp[i])) {
      error(key, "element " + std::to_string(i) + " is not finite");
      return false;
    }
  }
  std::copy(tmp, tmp + n, out);
  return true;
}

bool ConfigReader::get_vector(const std::string& key, std::vector<double>* out, std::size_t max_n) {
  known_.insert(key);
  const toml::node* node = find(key);
  if (!node) return false;
  const toml::array* a = node->as_array();
  if (!a || a->size() > max_n) {
    error(key, "expected an array of at most " + std::to_string(max_n) + " numbers");
    return false;
  }
  std::vector<double> v;
  for (std::size_t i = 0; i < a->size(); ++i) {
    const toml::node& e = *a->get(i);
    double x;
    if (e.is_floating_point())
      x = e.as_floating_point()->get();
    else if (e.is_integer())
      x = static_cast<double>(e.as_integer()->get());
    else {
      error(key, "element " + std::to_string(i) + " is " + type_name(e) + ", expected a number");
      return false;
    }
    if (!std::isfinite(x)) {
      error(key, "element " + std::to_string(i) + " is not finite");
      return false;
    }
    v.push_back(x);
  }
  *out = std::move(v);
  return true;
}

std::vector<std::string> ConfigReader::finish() {
  std::vector<std::string> leaves;
  collect_leaves(root_, "", &leaves);
  for (const std::string& k : leaves) {
    if (known_.count(k)) continue;
    bool under_prefix = false;
    for (const auto& p : known_prefixes_)
      if (k.rfind(p, 0) == 0) under_prefix = true;
    if (under_prefix) continue;
    std::string best;
    std::size_t best_d = 4;
    for (const auto& cand : known_) {
      const std::size_t d = edit_distance(k, cand);
      if (d < best_d) {
        best_d = d;
        best = cand;
      }
    }
    errors_.push_back(where(k) + ": unknown key" +
                      (best.empty() ? "" : " (did you mean " + best + "?)"));
  }
  return errors_;
}

}  // namespace echosight

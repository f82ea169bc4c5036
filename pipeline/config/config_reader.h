#pragma once
// ConfigReader: typed, range-checked reads of a TOML table with errors that name the file, the
// line, the key and why ("rig.toml:12: echo.beams: expected an integer in [1, 1024], got 5000").
// Every getter records its key as known, whether present or not; finish() then reports every
// key in the file that no getter asked for as unknown (with the closest known key as a hint),
// so a typo never silently falls back to a default.
#include <toml++/toml.h>

#include <set>
#include <string>
#include <vector>

namespace echosight {

class ConfigReader {
 public:
  ConfigReader(const toml::table& root, std::string file) : root_(root), file_(std::move(file)) {}

  bool has(const std::string& key) const;
  void get(const std::string& key, double* out, double lo, double hi);
  void get(const std::string& key, int* out, long long lo, long long hi);
  void get(const std::string& key, long long* out, long long lo, long long hi);
  void get(const std::string& key, bool* out);
  void get(const std::string& key, std::string* out, const std::vector<std::string>& allowed = {});
  // Fixed-length numeric array; returns true if the key was present and valid.
  bool get_array(const std::string& key, double* out, int n);
  // Numeric array of any length up to max_n; returns true if present and valid.
  bool get_vector(const std::string& key, std::vector<double>* out, std::size_t max_n);
  // Marks a whole table as known (its contents are read elsewhere).
  void know_prefix(const std::string& prefix) { known_prefixes_.push_back(prefix); }

  void error(const std::string& key, const std::string& why);
  std::vector<std::string> finish();  // all errors, unknown keys included
  const std::string& file() const { return file_; }

 private:
  const toml::node* find(const std::string& key) const;
  std::string where(const std::string& key) const;
  const toml::table& root_;
  std::string file_;
  std::set<std::string> known_;
  std::vector<std::string> known_prefixes_;
  std::vector<std::string> errors_;
};

}  // namespace echosight

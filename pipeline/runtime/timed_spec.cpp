#include "pipeline/runtime/timed_spec.h"

#include <cmath>
#include <cstdlib>

namespace echosight {

bool parse_spec_number(const std::string& text, double* out) {
  if (text.empty()) return false;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end != text.c_str() + text.size() || !std::isfinite(v)) return false;
  *out = v;
  return true;
}

bool parse_timed_spec(const std::string& s, TimedSpec* out, std::string* error) {
  const std::size_t at = s.find('@');
  if (at == std::string::npos || at == 0) {
    *error = "\"" + s + "\": expected NAME@SECONDS[:ARG]";
    return false;
  }
  out->name = s.substr(0, at);
  const std::string rest = s.substr(at + 1);
  const std::size_t colon = rest.find(':');
  if (!parse_spec_number(rest.substr(0, colon), &out->t_s) || !(out->t_s >= 0)) {
    *error = "\"" + s + "\": the time must be a number of seconds >= 0";
    return false;
  }
  out->arg.reset();
  if (colon != std::string::npos) out->arg = rest.substr(colon + 1);
  return true;
}

}  // namespace echosight

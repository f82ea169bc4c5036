#pragma once
// TimedSpec: the NAME@SECONDS[:ARG] form of a scheduled fault on the simulators' command lines
// (echosight-bridge-sim --fault, echosight-sim-video --fault). Each tool knows its own names
// and what ARG means; this splits the text and checks the time.
#include <optional>
#include <string>

namespace echosight {

struct TimedSpec {
  std::string name;
  double t_s = 0;                  // seconds of scan time, >= 0
  std::optional<std::string> arg;  // the text after ':', if any
};

// False with *error naming the text and what is wrong.
bool parse_timed_spec(const std::string& s, TimedSpec* out, std::string* error);

// ARG as a number: whole text, finite. False when it is not.
bool parse_spec_number(const std::string& text, double* out);

}  // namespace echosight

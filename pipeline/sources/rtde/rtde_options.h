#pragma once
// The RTDE client's settings ([poses] rtde_* in the config, docs/config.md, docs/ur-rtde.md),
// owned here and filled by config/ from TOML; RtdePoseSource takes them as they are. Params only
// (cmake/layers.txt, layer params).
#include <string>

#include "pipeline/sources/rtde/rtde_address.h"  // kDefaultPort

namespace echosight {

struct RtdeOptions {
  std::string host = "127.0.0.1";  // poses.path = "rtde://HOST[:PORT]"
  int port = rtde::kDefaultPort;
  double frequency_hz = 0;         // poses.rtde_frequency_hz; 0: from the controller version
                                   // (125 Hz CB3, 500 Hz e-Series)
  std::string extra_outputs;       // appended to the recipe (comma-separated), for diagnostics
  double connect_timeout_s = 2.0;  // poses.rtde_connect_timeout_s: TCP connect + handshake
  double stall_timeout_s = 1.0;    // poses.rtde_stall_timeout_s: no data for this long = the
                                   // controller went away
  double reconnect_min_s = 0.1, reconnect_max_s = 5.0;
  double late_s = 0.05;  // received this long after the (mapped) sample time = a late packet
};

}  // namespace echosight

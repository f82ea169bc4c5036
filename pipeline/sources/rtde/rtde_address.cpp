#include "pipeline/sources/rtde/rtde_address.h"

#include <cstdlib>

namespace echosight {

bool parse_rtde_address(const std::string& s, std::string* host, int* port, std::string* error) {
  std::string rest = s;
  if (rest.rfind("rtde://", 0) == 0)
    rest = rest.substr(7);
  else if (rest.find("://") != std::string::npos) {
    *error = "\"" + s + "\": expected rtde://HOST[:PORT]";
    return false;
  }
  int p = rtde::kDefaultPort;
  const std::size_t colon = rest.rfind(':');
  if (colon != std::string::npos) {
    const std::string ps = rest.substr(colon + 1);
    char* end = nullptr;
    const long v = std::strtol(ps.c_str(), &end, 10);
    if (ps.empty() || *end != '\0' || v < 1 || v > 65535) {
      *error = "\"" + s + "\": port must be a number in [1, 65535]";
      return false;
    }
    p = static_cast<int>(v);
    rest = rest.substr(0, colon);
  }
  if (rest.empty()) {
    *error = "\"" + s + "\": no host (expected rtde://HOST[:PORT])";
    return false;
  }
  *host = rest;
  *port = p;
  return true;
}

}  // namespace echosight

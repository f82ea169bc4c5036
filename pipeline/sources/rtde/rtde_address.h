#pragma once
// The UR controller's address as the config and --pose-source name it. Params only: config/
// parses it without seeing the RTDE client.
#include <cstdint>
#include <string>

namespace echosight {

namespace rtde {
constexpr std::uint16_t kDefaultPort = 30004;  // RTDE's TCP port on every UR controller
}  // namespace rtde

// "rtde://HOST[:PORT]" (or "HOST[:PORT]") -> host, port. False with *error set when malformed.
bool parse_rtde_address(const std::string& s, std::string* host, int* port, std::string* error);

}  // namespace echosight

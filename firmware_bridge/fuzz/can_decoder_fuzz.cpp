// libFuzzer target for the host's CAN decoding path (fuzz/can_fuzz_one.h): no crash, no
// sanitizer report, and no pose outside the DBC's ranges (a trap). Build and run with a seed
// corpus of real bridge traffic: scripts/fuzz-can (docs/can-protocol.md, "Fuzzing").
#include <cstddef>
#include <cstdint>

#include "firmware_bridge/fuzz/can_fuzz_one.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (echosight::can::can_fuzz_one(data, size) < 0) __builtin_trap();
  return 0;
}

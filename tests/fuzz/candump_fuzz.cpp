// Fuzz target: candump logs (firmware_bridge/host/candump_log.h CandumpReader), read to the end.
// A malformed line must come back as kBad with error() and line(), never as a crash.
#include "firmware_bridge/host/candump_log.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const echosight::fuzz::MemFile f(data, size);
  echosight::can::CandumpReader r(f.path());
  echosight::can::LogRecord rec;
  for (int k = 0; k < 100000; ++k)
    if (r.next(&rec) == echosight::can::CandumpReader::Result::kEnd) break;
  return 0;
}

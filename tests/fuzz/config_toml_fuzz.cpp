// Fuzz target: the TOML config (pipeline/config/config.h load_config, the --check-config path).
// Every problem must come back as a located message in ConfigResult::errors.
#include "pipeline/config/config.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const echosight::fuzz::MemFile f(data, size);
  (void)echosight::load_config(f.path());
  return 0;
}

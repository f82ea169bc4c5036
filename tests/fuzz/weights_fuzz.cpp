// Fuzz target: .esw weight files (inference/weights_file.h parse_weight_file), the format of
// the shipped PointNet and completion weights. Every problem must come back in WeightLoad::error.
#include "inference/weights_file.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  (void)echosight::seg::parse_weight_file(echosight::fuzz::as_string(data, size), "<fuzz>");
  return 0;
}

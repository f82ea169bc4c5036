// Fuzz target: .esseg segmentation datasets (inference/dataset/dataset_file.h read_dataset).
// Every problem must come back in DatasetRead::error.
#include "inference/dataset/dataset_file.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const echosight::fuzz::MemFile f(data, size);
  (void)echosight::seg::read_dataset(f.path());
  return 0;
}

// Fuzz target: .escmp completion datasets (inference/completion/completion_dataset_file.h
// read_completion_dataset). Every problem must come back in CompletionRead::error.
#include "inference/completion/completion_dataset_file.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const echosight::fuzz::MemFile f(data, size);
  (void)echosight::completion::read_completion_dataset(f.path());
  return 0;
}

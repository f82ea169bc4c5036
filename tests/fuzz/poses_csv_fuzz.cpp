// Fuzz target: poses.csv (pipeline/sources/csv_pose_source.h), read to its end. A malformed line
// must come back as kRejected with where it was, never as a crash.
#include "pipeline/sources/csv_pose_source.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const echosight::fuzz::MemFile f(data, size);
  echosight::CsvPoseSource s(f.path());
  echosight::PoseSample p;
  echosight::PoseReject why;
  std::uint64_t where = 0;
  for (int k = 0; k < 100000; ++k)
    if (s.read(&p, &why, &where) == echosight::PoseSource::ReadResult::kEnd) break;
  return 0;
}

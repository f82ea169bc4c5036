// Fuzz target: STL scene meshes, ASCII and binary (pipeline/sim/mesh_io.h load_stl). A located
// MeshError is the expected answer to a broken file; anything else is a finding.
#include "pipeline/sim/mesh_io.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const echosight::fuzz::MemFile f(data, size);
  try {
    (void)echosight::load_stl(f.path());
  } catch (const echosight::MeshError&) {
  }
  return 0;
}

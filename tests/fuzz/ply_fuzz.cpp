// Fuzz target: PLY scene meshes, ASCII and binary little-endian (pipeline/sim/mesh_io.h
// load_ply). A located MeshError is the expected answer to a broken file; anything else is a
// finding.
#include "pipeline/sim/mesh_io.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const echosight::fuzz::MemFile f(data, size);
  try {
    (void)echosight::load_ply(f.path());
  } catch (const echosight::MeshError&) {
  }
  return 0;
}

// Fuzz target: PLUS sequence metafiles (.mha header and body, pipeline/sources/mha_sequence.h):
// open, every per-frame field and transform, then up to 8 frames streamed (raw or zlib). A
// std::runtime_error from open() is the expected answer to a broken header; a body error must
// come back as failed() with error(), never as a crash.
#include <stdexcept>
#include <vector>

#include "pipeline/sources/mha_sequence.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const echosight::fuzz::MemFile f(data, size);
  echosight::MhaSequence m;
  try {
    m.open(f.path());
  } catch (const std::runtime_error&) {
    return 0;
  }
  for (std::size_t i = 0; i < m.frame_count() && i < 64; ++i) {
    (void)m.timestamp(i);
    (void)m.image_ok(i);
    for (const std::string& name : m.transform_names()) (void)m.transform(i, name);
  }
  // The harness's own buffer: frames this large cannot come from a file this small unless
  // compressed, and libFuzzer's inputs are small.
  if (m.frame_bytes() == 0 || m.frame_bytes() > (64u << 20)) return 0;
  std::vector<std::uint8_t> frame(m.frame_bytes());
  for (int k = 0; k < 8 && m.read_next_frame(frame.data()); ++k) {
  }
  return 0;
}

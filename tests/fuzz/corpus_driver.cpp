// The regression pass over the fuzz targets' corpora (ctest Fuzz.*):
//   echosight_fuzz_regress TARGET CORPUS_DIR_OR_FILE...
// runs the target's entry point (its LLVMFuzzerTestOneInput, renamed echosight_fuzz_TARGET by
// tests/fuzz/CMakeLists.txt) once on every file of the folders and files named, in name order,
// as libFuzzer would on replay. A crash, a sanitizer report or a hang (ctest's timeout) fails
// it.
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#define ECHOSIGHT_FUZZ_TARGET(name) \
  extern "C" int echosight_fuzz_##name(const std::uint8_t* data, std::size_t size);
#include <fuzz_targets.inc>  // generated: ECHOSIGHT_FUZZ_TARGET(name) per target
#undef ECHOSIGHT_FUZZ_TARGET

namespace {
struct Target {
  const char* name;
  int (*run)(const std::uint8_t*, std::size_t);
};
#define ECHOSIGHT_FUZZ_TARGET(name) {#name, echosight_fuzz_##name},
const Target kTargets[] = {
#include <fuzz_targets.inc>  // generated: ECHOSIGHT_FUZZ_TARGET(name) per target
};
#undef ECHOSIGHT_FUZZ_TARGET
}  // namespace

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  const Target* target = nullptr;
  for (const Target& t : kTargets)
    if (argc >= 2 && std::strcmp(argv[1], t.name) == 0) target = &t;
  if (!target) {
    std::fprintf(stderr, "usage: %s TARGET CORPUS_DIR_OR_FILE...\nTARGET: one of", argv[0]);
    for (const Target& t : kTargets) std::fprintf(stderr, " %s", t.name);
    std::fprintf(stderr, "\n");
    return 2;
  }
  std::vector<fs::path> inputs;
  for (int i = 2; i < argc; ++i) {
    const fs::path p = argv[i];
    std::error_code ec;
    if (fs::is_directory(p, ec)) {
      for (const fs::directory_entry& e : fs::recursive_directory_iterator(p))
        if (e.is_regular_file()) inputs.push_back(e.path());
    } else if (fs::is_regular_file(p, ec)) {
      inputs.push_back(p);
    } else {
      std::fprintf(stderr, "%s: %s: no such file or folder\n", argv[0], argv[i]);
      return 2;
    }
  }
  std::sort(inputs.begin(), inputs.end());
  if (inputs.empty()) {
    std::fprintf(stderr, "%s %s: no inputs\n", argv[0], target->name);
    return 2;
  }
  for (const fs::path& p : inputs) {
    std::ifstream f(p, std::ios::binary);
    const std::vector<char> bytes((std::istreambuf_iterator<char>(f)),
                                  std::istreambuf_iterator<char>());
    target->run(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
  }
  std::printf("%s %s: %zu inputs, no finding\n", argv[0], target->name, inputs.size());
  return 0;
}

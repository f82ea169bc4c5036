// Fuzz target: an image folder's frames.csv (pipeline/sources/image_folder_source.h), the index
// the folder replay reads first; then every listed frame is asked for (the images are missing,
// so each is counted as a rejected frame). A std::runtime_error naming the line is the
// expected answer to a broken index.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <vector>

#include "pipeline/sources/image_folder_source.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // The reader wants a folder: one per process, its frames.csv rewritten for every input.
  static const std::string dir = [] {
    const auto d = std::filesystem::temp_directory_path() /
                   ("echosight-fuzz-frames-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d.string();
  }();
  std::ofstream(dir + "/frames.csv", std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  constexpr int kW = 64, kH = 48;
  try {
    echosight::ImageFolderSource s(dir, kW, kH);
    std::vector<std::uint8_t> frame(kW * kH);
    echosight::FrameInfo info;
    for (int k = 0; k < 1000; ++k)
      if (s.read(frame.data(), &info) == echosight::FrameSource::ReadResult::kEnd) break;
  } catch (const std::runtime_error&) {
  }
  return 0;
}

#pragma once
// Shared by the fuzz targets (tests/fuzz/*_fuzz.cpp, docs/reliability.md): each defines
// LLVMFuzzerTestOneInput, which libFuzzer calls (scripts/fuzz, an ECHOSIGHT_FUZZ build) or
// corpus_driver.cpp calls once per corpus file (the ctest regression pass, Fuzz.*).
//
// A reader that takes a path gets the input through a MemFile: an anonymous in-memory file
// (memfd) reached as /proc/self/fd/N, so no fuzz iteration touches the disk.
#include <sys/mman.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

namespace echosight::fuzz {

class MemFile {
 public:
  MemFile(const std::uint8_t* data, std::size_t size) : fd_(::memfd_create("echosight-fuzz", 0)) {
    if (fd_ < 0) std::abort();  // the harness cannot run: not a finding of the reader
    for (std::size_t done = 0; done < size;) {
      const ssize_t n = ::write(fd_, data + done, size - done);
      if (n <= 0) std::abort();
      done += static_cast<std::size_t>(n);
    }
    path_ = "/proc/self/fd/" + std::to_string(fd_);
  }
  ~MemFile() { ::close(fd_); }
  MemFile(const MemFile&) = delete;
  MemFile& operator=(const MemFile&) = delete;
  const std::string& path() const { return path_; }

 private:
  int fd_;
  std::string path_;
};

inline std::string as_string(const std::uint8_t* data, std::size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

}  // namespace echosight::fuzz

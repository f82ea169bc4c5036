#pragma once
// AtomicFile: a file that appears whole or not at all, as a checkpoint must survive a crash or a
// power cut: written to PATH.tmp, fsync'ed, renamed over PATH, and the folder fsync'ed (so the
// rename itself is on disk). A reader never sees a half-written PATH: after a crash it finds the
// previous complete file (and perhaps a stale PATH.tmp, which the next write replaces).
// Contract: POSIX calls only, no allocation after construction (the checkpoint writer's thread);
// every failure is reported by ok() / error() naming the file and the call, never thrown.
#include <cstddef>
#include <string>

namespace echosight {

class AtomicFile {
 public:
  explicit AtomicFile(std::string path);
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;
  ~AtomicFile();

  // Opens PATH.tmp (truncated). The calls below do nothing once one has failed.
  bool begin() noexcept;
  bool write(const void* data, std::size_t n) noexcept;
  // fsync, close, rename, fsync of the folder. On failure the temporary file is removed.
  bool commit() noexcept;
  const char* error() const noexcept { return error_; }
  const std::string& path() const noexcept { return path_; }

 private:
  void fail(const char* what, int err) noexcept;
  std::string path_, tmp_, dir_;
  int fd_ = -1;
  bool failed_ = false;
  char error_[320] = "";
};

}  // namespace echosight

#include "pipeline/output/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

namespace echosight {

AtomicFile::AtomicFile(std::string path)
    : path_(std::move(path)),
      tmp_(path_ + ".tmp"),
      dir_(std::filesystem::path(path_).parent_path().string()) {
  // assign(1, '.'), not = ".": GCC 12's -Wrestrict misreads the latter at -O2 (a known false
  // positive, GCC bug 105329) and -Werror builds without unity sources stop on it.
  if (dir_.empty()) dir_.assign(1, '.');
}

AtomicFile::~AtomicFile() {
  if (fd_ >= 0) {
    ::close(fd_);
    ::unlink(tmp_.c_str());
  }
}

void AtomicFile::fail(const char* what, int err) noexcept {
  if (!failed_)
    std::snprintf(error_, sizeof error_, "%s: %s: %s", tmp_.c_str(), what, std::strerror(err));
  failed_ = true;
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
  ::unlink(tmp_.c_str());
}

bool AtomicFile::begin() noexcept {
  failed_ = false;
  error_[0] = 0;
  if (fd_ >= 0) ::close(fd_);
  fd_ = ::open(tmp_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) fail("open", errno);
  return !failed_;
}

bool AtomicFile::write(const void* data, std::size_t n) noexcept {
  const auto* p = static_cast<const char*>(data);
  while (!failed_ && n > 0) {
    const ssize_t w = ::write(fd_, p, n);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) {
      fail("write", w < 0 ? errno : ENOSPC);
      break;
    }
    p += w;
    n -= static_cast<std::size_t>(w);
  }
  return !failed_;
}

bool AtomicFile::commit() noexcept {
  if (failed_) return false;
  if (::fsync(fd_) != 0) return fail("fsync", errno), false;
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0) return fail("close", errno), false;
  if (::rename(tmp_.c_str(), path_.c_str()) != 0) return fail("rename", errno), false;
  const int d = ::open(dir_.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (d >= 0) {
    ::fsync(d);  // the rename on disk; a folder that cannot be fsync'ed (some FUSE) is no error
    ::close(d);
  }
  return true;
}

}  // namespace echosight

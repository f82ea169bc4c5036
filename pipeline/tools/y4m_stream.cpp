#include "pipeline/tools/y4m_stream.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/ioctl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <stdexcept>

namespace echosight {

Y4mStream::Y4mStream(const std::string& path, int width, int height, double fps)
    : path_(path), width_(width), height_(height) {
  ::signal(SIGPIPE, SIG_IGN);
  const long num = std::lround(fps * 1000);
  header_ = "YUV4MPEG2 W" + std::to_string(width) + " H" + std::to_string(height) + " F" +
            std::to_string(num) + ":1000 Ip A1:1 Cmono\n";
  struct stat st {};
  pipe_ = ::stat(path.c_str(), &st) == 0 && S_ISFIFO(st.st_mode);
  if (!pipe_ && !connect())
    throw std::runtime_error(path + ": cannot create: " + std::strerror(errno));
}

Y4mStream::~Y4mStream() { disconnect(); }

void Y4mStream::disconnect() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

bool Y4mStream::connect() {
  if (pipe_) {
    // ENXIO: no reader yet. The fd is made blocking once open so a frame goes out whole.
    fd_ = ::open(path_.c_str(), O_WRONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd_ < 0) return false;
    // Room for a few frames (the default 64 KB holds not even one); the kernel caps it at
    // /proc/sys/fs/pipe-max-size.
    const long frame = 6L + static_cast<long>(width_) * height_;
    for (long want = 4 * frame; want >= frame; want /= 2)
      if (::fcntl(fd_, F_SETPIPE_SZ, static_cast<int>(want)) >= 0) break;
    capacity_ = ::fcntl(fd_, F_GETPIPE_SZ);
  } else {
    fd_ = ::open(path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd_ < 0) return false;
  }
  ++connects_;
  if (!write_all(header_.data(), header_.size())) {
    disconnect();
    return false;
  }
  return true;
}

bool Y4mStream::write_all(const void* p, std::size_t n) {
  const char* c = static_cast<const char*>(p);
  while (n > 0) {
    const ssize_t w = ::write(fd_, c, n);
    if (w < 0 && errno == EINTR) continue;
    if (w < 0 && errno == EAGAIN) {  // the rest of a frame we made room for: wait for it
      pollfd pf{fd_, POLLOUT, 0};
      ::poll(&pf, 1, 100);
      continue;
    }
    if (w <= 0) return false;
    c += w;
    n -= static_cast<std::size_t>(w);
  }
  return true;
}

// A FIFO's write end reports POLLERR once its last reader has gone. Checked before each frame:
// a frame skipped for want of room would otherwise never see EPIPE, and a new reader would
// attach to the middle of the old stream, with no header.
bool Y4mStream::reader_gone() const {
  pollfd p{fd_, POLLOUT, 0};
  return ::poll(&p, 1, 0) > 0 && (p.revents & (POLLERR | POLLHUP));
}

bool Y4mStream::write_frame(const std::uint8_t* grey) {
  if (pipe_ && fd_ >= 0 && reader_gone()) disconnect();
  if (fd_ < 0 && !connect()) {
    ++lost_;
    return false;
  }
  const std::size_t n = static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_);
  if (pipe_ && capacity_ > 0) {
    // A capture device never waits for its consumer: no room for the frame, the frame is lost.
    int unread = 0;
    if (::ioctl(fd_, FIONREAD, &unread) == 0 && capacity_ - unread < static_cast<long>(n + 6)) {
      ++dropped_full_;
      return false;
    }
  }
  if (!write_all("FRAME\n", 6) || !write_all(grey, n)) {
    disconnect();  // the reader went away (EPIPE): wait for the next one
    ++lost_;
    return false;
  }
  ++written_;
  return true;
}

void Y4mStream::write_torn_frame(const std::uint8_t* grey, std::size_t bytes) {
  if (fd_ < 0 && !connect()) {
    ++lost_;
    return;
  }
  if (write_all("FRAME\n", 6)) write_all(grey, bytes);
  disconnect();
}

}  // namespace echosight

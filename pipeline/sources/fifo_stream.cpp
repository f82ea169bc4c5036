#include "pipeline/sources/fifo_stream.h"

#include <poll.h>
#include <unistd.h>

namespace echosight {

FifoWriter fifo_writer(int read_fd) noexcept {
  pollfd p{read_fd, POLLIN, 0};
  if (::poll(&p, 1, 0) <= 0) return FifoWriter::kNone;
  if (p.revents & POLLHUP) return FifoWriter::kGone;
  return (p.revents & POLLIN) ? FifoWriter::kConnected : FifoWriter::kNone;
}

void drain_dead_writer(int read_fd) noexcept {
  if (fifo_writer(read_fd) != FifoWriter::kGone) return;
  char buf[4096];
  while (::read(read_fd, buf, sizeof buf) > 0) {
  }
}

}  // namespace echosight

#include "pipeline/igtl/igtl_clients.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/tcp.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace echosight {

namespace {

constexpr std::size_t kHeaderBytes = 58;  // OpenIGTLink v1-v3 header
constexpr std::uint64_t kMaxIncomingBody = 64ull << 20;

std::uint64_t be64(const std::uint8_t* p) {
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v = (v << 8) | p[i];
  return v;
}

// An OpenIGTLink header a client may send: version 1..3, a printable type name, a body of a
// sane size.
bool plausible_header(const std::uint8_t* h) {
  const int version = (h[0] << 8) | h[1];
  if (version < 1 || version > 3) return false;
  if (h[2] == 0) return false;  // empty type name
  for (int i = 2; i < 14; ++i)
    if (h[i] != 0 && (h[i] < 0x20 || h[i] > 0x7e)) return false;
  return be64(h + 42) <= kMaxIncomingBody;
}

}  // namespace

IgtlClients::IgtlClients(const std::string& bind, int port, int max_clients,
                         std::size_t buffer_bytes)
    : buffer_bytes_(buffer_bytes),
      clients_(new Client[max_clients > 0 ? max_clients : 1]),
      max_clients_(max_clients > 0 ? max_clients : 1) {
  for (int i = 0; i < max_clients_; ++i) clients_[i].out.reset(new std::uint8_t[buffer_bytes_]);
  const std::string where = "[igtl] " + bind + ":" + std::to_string(port);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  if (inet_pton(AF_INET, bind.c_str(), &a.sin_addr) != 1)
    throw std::runtime_error(where + ": not an IPv4 address");
  listen_fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (listen_fd_ < 0) throw std::runtime_error(where + ": socket: " + std::strerror(errno));
  const int one = 1;
  (void)::setsockopt(listen_fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  if (::bind(listen_fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 ||
      ::listen(listen_fd_, 8) != 0) {
    const int e = errno;
    ::close(listen_fd_);
    throw std::runtime_error(where + ": " + std::strerror(e));
  }
  socklen_t len = sizeof a;
  ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&a), &len);
  port_ = ntohs(a.sin_port);
}

IgtlClients::~IgtlClients() {
  for (int i = 0; i < max_clients_; ++i)
    if (clients_[i].fd >= 0) ::close(clients_[i].fd);
  if (listen_fd_ >= 0) ::close(listen_fd_);
}

void IgtlClients::drop(Client& c, std::atomic<std::uint64_t>& why) noexcept {
  ::close(c.fd);
  c.fd = -1;
  c.head = c.tail = c.header_got = 0;
  c.skip = 0;
  why.fetch_add(1, std::memory_order_relaxed);
  connected_.fetch_sub(1, std::memory_order_relaxed);
}

bool IgtlClients::read_from(Client& c) noexcept {
  std::uint8_t buf[4096];
  for (;;) {
    const ssize_t n = ::recv(c.fd, buf, sizeof buf, MSG_DONTWAIT);
    if (n == 0) {
      drop(c, closed_);
      return false;
    }
    if (n < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return true;
      drop(c, closed_);
      return false;
    }
    for (ssize_t i = 0; i < n;) {
      if (c.skip > 0) {
        const std::uint64_t k = std::min<std::uint64_t>(c.skip, static_cast<std::uint64_t>(n - i));
        c.skip -= k;
        i += static_cast<ssize_t>(k);
        continue;
      }
      const std::size_t k = std::min(kHeaderBytes - c.header_got, static_cast<std::size_t>(n - i));
      std::memcpy(c.header + c.header_got, buf + i, k);
      c.header_got += k;
      i += static_cast<ssize_t>(k);
      if (c.header_got == kHeaderBytes) {
        if (!plausible_header(c.header)) {
          drop(c, garbage_);
          return false;
        }
        c.skip = be64(c.header + 42);
        c.header_got = 0;
      }
    }
  }
}

bool IgtlClients::send_to(Client& c) noexcept {
  while (c.head < c.tail) {
    const ssize_t n =
        ::send(c.fd, c.out.get() + c.head, c.tail - c.head, MSG_DONTWAIT | MSG_NOSIGNAL);
    if (n < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return true;
      drop(c, closed_);
      return false;
    }
    c.head += static_cast<std::size_t>(n);
    sent_.fetch_add(static_cast<std::uint64_t>(n), std::memory_order_relaxed);
  }
  c.head = c.tail = 0;
  return true;
}

bool IgtlClients::poll() noexcept {
  bool did = false;
  for (;;) {
    const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd < 0) break;
    did = true;
    Client* slot = nullptr;
    for (int i = 0; i < max_clients_ && !slot; ++i)
      if (clients_[i].fd < 0) slot = &clients_[i];
    if (slot == nullptr) {
      ::close(fd);
      refused_.fetch_add(1, std::memory_order_relaxed);
      continue;
    }
    const int one = 1;
    (void)::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    slot->fd = fd;
    slot->head = slot->tail = slot->header_got = 0;
    slot->skip = 0;
    accepted_.fetch_add(1, std::memory_order_relaxed);
    connected_.fetch_add(1, std::memory_order_relaxed);
  }
  for (int i = 0; i < max_clients_; ++i) {
    Client& c = clients_[i];
    if (c.fd < 0) continue;
    if (!read_from(c)) {
      did = true;
      continue;
    }
    if (c.head < c.tail) {
      const std::size_t before = c.head;
      if (!send_to(c) || c.head != before || c.tail == 0) did = true;
    }
  }
  return did;
}

void IgtlClients::broadcast(const void* data, std::size_t size) noexcept {
  for (int i = 0; i < max_clients_; ++i) {
    Client& c = clients_[i];
    if (c.fd < 0) continue;
    if (c.head > 0 && c.tail + size > buffer_bytes_) {  // make room at the front
      std::memmove(c.out.get(), c.out.get() + c.head, c.tail - c.head);
      c.tail -= c.head;
      c.head = 0;
    }
    if (c.tail + size > buffer_bytes_) {
      drop(c, stalled_);
      continue;
    }
    std::memcpy(c.out.get() + c.tail, data, size);
    c.tail += size;
    (void)send_to(c);
  }
}

}  // namespace echosight

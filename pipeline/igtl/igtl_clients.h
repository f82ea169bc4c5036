#pragma once
// IgtlClients: the OpenIGTLink server's sockets. A non-blocking listening TCP socket and up to
// max_clients connections, each with its own preallocated send buffer. Nothing here blocks:
// a client whose buffer cannot take the next message (it stopped reading: a stalled viewer,
// a dead link) is dropped and counted; so is one that sends what is not OpenIGTLink (a header
// with an unknown version or an absurd body size). Messages a client sends (GET_, STT_, ...)
// are read and skipped: the server streams regardless.
//
// Contract: constructed on the main thread (binds and listens; throws std::runtime_error
// naming the address and the reason); poll() / broadcast() on the server's thread only.
#include <netinet/in.h>

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

namespace echosight {

class IgtlClients {
 public:
  IgtlClients(const std::string& bind, int port, int max_clients, std::size_t buffer_bytes);
  ~IgtlClients();
  IgtlClients(const IgtlClients&) = delete;
  IgtlClients& operator=(const IgtlClients&) = delete;

  int port() const noexcept { return port_; }  // the bound port (port 0 asks for a free one)
  // Accepts, reads and skips what clients send, sends what is queued. Returns true when it did
  // anything.
  bool poll() noexcept;
  // Queues one packed message for every connected client.
  void broadcast(const void* data, std::size_t size) noexcept;
  int connected() const noexcept { return connected_.load(std::memory_order_relaxed); }

  // Counters (any thread).
  std::uint64_t accepted() const noexcept { return accepted_.load(std::memory_order_relaxed); }
  std::uint64_t refused() const noexcept { return refused_.load(std::memory_order_relaxed); }
  std::uint64_t dropped_stalled() const noexcept {
    return stalled_.load(std::memory_order_relaxed);
  }
  std::uint64_t dropped_garbage() const noexcept {
    return garbage_.load(std::memory_order_relaxed);
  }
  std::uint64_t closed() const noexcept { return closed_.load(std::memory_order_relaxed); }
  std::uint64_t bytes_sent() const noexcept { return sent_.load(std::memory_order_relaxed); }

 private:
  struct Client {
    int fd = -1;
    std::unique_ptr<std::uint8_t[]> out;
    std::size_t head = 0, tail = 0;  // bytes [head, tail) wait to be sent
    std::uint8_t header[58];         // an incoming message's header being read
    std::size_t header_got = 0;
    std::uint64_t skip = 0;  // body bytes of an incoming message still to skip
  };
  void drop(Client& c, std::atomic<std::uint64_t>& why) noexcept;
  bool read_from(Client& c) noexcept;  // false: dropped
  bool send_to(Client& c) noexcept;    // false: dropped

  int listen_fd_ = -1, port_ = 0;
  std::size_t buffer_bytes_;
  std::unique_ptr<Client[]> clients_;
  int max_clients_;
  std::atomic<int> connected_{0};
  std::atomic<std::uint64_t> accepted_{0}, refused_{0}, stalled_{0}, garbage_{0}, closed_{0},
      sent_{0};
};

}  // namespace echosight

#include "pipeline/runtime/signal_routing.h"

#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>

namespace echosight {

namespace {

std::atomic<pid_t> g_signal_thread{0};

void forward_to_signal_thread(int sig) {
  const int saved = errno;
  syscall(SYS_tgkill, getpid(), g_signal_thread.load(std::memory_order_relaxed), sig);
  errno = saved;
}

}  // namespace

int route_signals_to_this_thread(const sigset_t& signals) noexcept {
  g_signal_thread.store(static_cast<pid_t>(syscall(SYS_gettid)), std::memory_order_relaxed);
  if (const int e = pthread_sigmask(SIG_BLOCK, &signals, nullptr); e != 0) return e;
  struct sigaction sa {};
  sa.sa_handler = forward_to_signal_thread;
  sa.sa_flags = SA_RESTART;
  sigfillset(&sa.sa_mask);
  for (int sig = 1; sig < NSIG; ++sig)
    if (sigismember(&signals, sig) == 1 && sigaction(sig, &sa, nullptr) != 0) return errno;
  return 0;
}

}  // namespace echosight

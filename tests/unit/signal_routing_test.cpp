// A thread started before the signal thread blocked its signals (as OpenBLAS starts one before
// echosightd's main) must not take a routed signal's default action: the signal is forwarded
// and sigtimedwait in the routing thread receives it.
#include "pipeline/runtime/signal_routing.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <thread>

TEST(SignalRouting, ASignalTakenByAnEarlierThreadReachesTheSignalThread) {
  std::atomic<bool> stop{false};
  // Started first: its mask is the empty one of this thread now, like a library's pool thread.
  std::thread early([&stop] {
    while (!stop.load()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  });
  sigset_t sigs;
  sigemptyset(&sigs);
  sigaddset(&sigs, SIGUSR2);  // default action: terminate the process
  ASSERT_EQ(echosight::route_signals_to_this_thread(sigs), 0);
  for (int i = 0; i < 20; ++i) {
    // This thread blocks SIGUSR2, so the kernel hands it to the early thread.
    ASSERT_EQ(kill(getpid(), SIGUSR2), 0);
    const timespec to{5, 0};
    EXPECT_EQ(sigtimedwait(&sigs, nullptr, &to), SIGUSR2) << "round " << i;
  }
  stop = true;
  early.join();
}

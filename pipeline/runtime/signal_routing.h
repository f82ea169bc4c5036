#pragma once
// Routes the process's control signals (SIGINT, SIGTERM, SIGUSR1, SIGHUP...) to one thread that
// takes them with sigtimedwait.
//
// Blocking them in main is not enough: a shared library may start threads before main runs
// (OpenBLAS, pulled in through OpenCV's LAPACK, starts its pool in its constructor), and those
// threads keep an empty mask. The kernel may hand a process-directed signal to any thread that
// does not block it, and there the default action ends the process (SIGUSR1, SIGHUP), so a
// stage-table request or a config reload could kill the daemon. route_signals_to_this_thread
// blocks the set in the calling thread (threads it starts later inherit that) and installs a
// handler for each signal that re-sends it to the calling thread (tgkill), where it waits,
// blocked, for sigtimedwait. The handler only calls tgkill: async-signal-safe.
#include <signal.h>

namespace echosight {

// Call once, from the thread that will sigtimedwait on `signals`, before starting threads.
// Returns 0, or the errno of the call that failed.
int route_signals_to_this_thread(const sigset_t& signals) noexcept;

}  // namespace echosight

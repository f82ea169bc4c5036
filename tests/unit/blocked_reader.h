#pragma once
// For tests that write a pipe a reader thread of the same process reads: wait until the reader
// has taken every byte written so far and sits blocked waiting for more (in poll, ppoll or
// read: read from /proc/self/task/TID/syscall, x86-64 numbers). Checking the pipe first and
// the reader second makes the blocking call one begun after that read, so the next bytes
// written arrive while it waits: the test's order of events holds on any machine, however
// loaded, with no sleep that guesses how long the reader takes.
#include <sys/ioctl.h>
#include <sys/syscall.h>
#include <sys/types.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <string>
#include <thread>

namespace echosight::test {

inline pid_t this_thread_id() { return static_cast<pid_t>(::syscall(SYS_gettid)); }

inline bool blocked_waiting(pid_t tid) {
  std::ifstream f("/proc/self/task/" + std::to_string(tid) + "/syscall");
  long nr = -1;
  return (f >> nr) && (nr == SYS_poll || nr == SYS_ppoll || nr == SYS_read);
}

// fd: the writer's end of the pipe (FIONREAD counts the bytes not yet read). Gives up after
// 10 s (the test's expectations then say what went wrong).
inline void wait_until_reader_waits(pid_t reader, int fd) {
  for (int i = 0; i < 200000; ++i) {
    int in_pipe = 1;
    if (::ioctl(fd, FIONREAD, &in_pipe) == 0 && in_pipe == 0 && blocked_waiting(reader)) return;
    std::this_thread::sleep_for(std::chrono::microseconds(50));
  }
}

}  // namespace echosight::test

#pragma once
// Runs a command line through /bin/sh for the tests that drive the programs as a user does:
// stdout and stderr together, and the exit status (-1 when the shell did not exit normally).
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <string>

namespace echosight::test {

struct ShellResult {
  int code = -1;
  std::string output;
};

inline ShellResult run_shell(const std::string& cmd) {
  ShellResult r;
  FILE* p = ::popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  while (std::size_t n = std::fread(buf.data(), 1, buf.size(), p)) r.output.append(buf.data(), n);
  const int st = ::pclose(p);
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

}  // namespace echosight::test

#pragma once
// RigProcess: one program of the soak rig (bridge simulator, video, daemon, headset) started
// the way its supervisor would start it: its own argv and environment, stdout/stderr to a log
// file, optionally one inherited socket as fd 3. Signals, exit status, RSS.
#include <sys/types.h>

#include <string>
#include <vector>

namespace echosight::hil {

class RigProcess {
 public:
  RigProcess() = default;
  // Throws std::runtime_error naming argv[0] if it cannot be started.
  RigProcess(const std::vector<std::string>& argv, const std::string& log_path,
             const std::vector<std::string>& extra_env = {}, int fd3 = -1);
  RigProcess(RigProcess&& o) noexcept;
  RigProcess& operator=(RigProcess&& o) noexcept;
  ~RigProcess();

  pid_t pid() const { return pid_; }
  bool running();  // false once it has exited (status then kept)
  void signal(int sig) const;
  int wait(double timeout_s);  // exit code, 128 + signal, or -1 on timeout
  int exit_code() const { return exit_code_; }
  long rss_kib() const;  // VmRSS from /proc, -1 if gone

 private:
  pid_t pid_ = -1;
  int exit_code_ = -1;
};

}  // namespace echosight::hil

#pragma once
// candump log files (can-utils `candump -L` / `canplayer` / `log2asc` format), one frame a line:
//   (1436509052.249713) can0 123#1122334455667788      classic, 11-bit id (3 hex digits)
//   (1436509052.249713) can0 12345678#11223344         classic, 29-bit id (8 hex digits)
//   (1436509052.249713) can0 123#R                     remote request
//   (1436509052.249713) can0 120##31122...             CAN FD: "##", one hex digit of flags
//                                                       (1 = BRS, 2 = ESI), then the data
//   (1436509052.249713) can0 20000040#0000000000000000 error frame (id | CAN_ERR_FLAG)
// The stamp is seconds.microseconds of the recording host's wall clock.
// format / parse do not allocate; CandumpReader reads a file line by line (main thread).
#include <cstdint>
#include <cstdio>
#include <string>

#include "firmware_bridge/core/can_frame.h"
#include "pipeline/runtime/clock.h"

namespace echosight::can {

struct LogRecord {
  TimeNs t_ns = 0;  // the line's stamp, ns (wall clock of the recorder)
  char iface[16] = "can0";
  CanFrame frame;
};

// One line without the newline into buf (at least 200 bytes); returns its length.
int format_candump(const LogRecord& r, char* buf, int cap) noexcept;
// Parses one line (trailing newline allowed). False with *error (a static string) if malformed.
bool parse_candump(const char* line, LogRecord* out, const char** error) noexcept;

class CandumpReader {
 public:
  // Throws std::runtime_error naming the file when it cannot be opened.
  explicit CandumpReader(const std::string& path);
  ~CandumpReader();
  CandumpReader(const CandumpReader&) = delete;
  CandumpReader& operator=(const CandumpReader&) = delete;
  // Next record. kBad: the line was malformed (error() says why, line() where); kEnd at EOF.
  enum class Result { kRecord, kBad, kEnd };
  Result next(LogRecord* out);
  std::uint64_t line() const { return line_; }
  const char* error() const { return error_; }

 private:
  std::FILE* f_ = nullptr;
  std::uint64_t line_ = 0;
  const char* error_ = "";
  char buf_[512];
};

}  // namespace echosight::can

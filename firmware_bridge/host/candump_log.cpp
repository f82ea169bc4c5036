#include "firmware_bridge/host/candump_log.h"

#include <cstring>
#include <stdexcept>

namespace echosight::can {

namespace {

constexpr std::uint32_t kErrFlag = 0x20000000U;

int hex_digit(char c) noexcept {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}

}  // namespace

int format_candump(const LogRecord& r, char* buf, int cap) noexcept {
  const CanFrame& f = r.frame;
  const long long sec = r.t_ns / kNsPerSecond;
  const long long usec = (r.t_ns % kNsPerSecond) / 1000;
  int n =
      std::snprintf(buf, static_cast<std::size_t>(cap), "(%lld.%06lld) %s ", sec, usec, r.iface);
  if (n < 0 || n >= cap) return 0;
  if (f.is_error())
    n += std::snprintf(buf + n, static_cast<std::size_t>(cap - n), "%08X#", f.id | kErrFlag);
  else if (f.flags & CanFrame::kExtended)
    n += std::snprintf(buf + n, static_cast<std::size_t>(cap - n), "%08X#", f.id & 0x1FFFFFFFU);
  else
    n += std::snprintf(buf + n, static_cast<std::size_t>(cap - n), "%03X#", f.id & 0x7FFU);
  if (f.is_fd()) {
    const int fl = ((f.flags & CanFrame::kBrs) ? 1 : 0) | ((f.flags & CanFrame::kEsi) ? 2 : 0);
    n += std::snprintf(buf + n, static_cast<std::size_t>(cap - n), "#%X", fl);
  } else if (f.flags & CanFrame::kRtr) {
    n += std::snprintf(buf + n, static_cast<std::size_t>(cap - n), "R");
    return n;
  }
  static const char kHex[] = "0123456789ABCDEF";
  for (int i = 0; i < f.len && n + 3 < cap; ++i) {
    buf[n++] = kHex[f.data[i] >> 4];
    buf[n++] = kHex[f.data[i] & 15];
  }
  buf[n] = '\0';
  return n;
}

bool parse_candump(const char* s, LogRecord* out, const char** error) noexcept {
  *out = LogRecord{};
  const char* p = s;
  while (*p == ' ' || *p == '\t') ++p;
  if (*p != '(') return *error = "expected '(' and a timestamp", false;
  ++p;
  long long sec = 0, usec = 0;
  int digits = 0;
  while (*p >= '0' && *p <= '9' && digits < 12) sec = sec * 10 + (*p++ - '0'), ++digits;
  if (digits == 0 || *p != '.') return *error = "bad timestamp seconds", false;
  if (sec > 9'000'000'000LL) return *error = "timestamp beyond year 2255", false;  // ns in int64
  ++p;
  digits = 0;
  while (*p >= '0' && *p <= '9') {
    if (digits < 6) usec = usec * 10 + (*p - '0');
    ++digits;
    ++p;
  }
  if (digits == 0) return *error = "bad timestamp fraction", false;
  for (int d = digits; d < 6; ++d) usec *= 10;
  if (*p != ')') return *error = "expected ')' after the timestamp", false;
  ++p;
  out->t_ns = sec * kNsPerSecond + usec * 1000;
  if (*p != ' ') return *error = "expected a space before the interface", false;
  while (*p == ' ') ++p;
  int k = 0;
  while (*p && *p != ' ' && k < 15) out->iface[k++] = *p++;
  out->iface[k] = '\0';
  if (k == 0 || *p != ' ') return *error = "bad interface name", false;
  while (*p == ' ') ++p;
  // Identifier.
  std::uint32_t id = 0;
  int id_digits = 0;
  for (int h; (h = hex_digit(*p)) >= 0 && id_digits < 9; ++p, ++id_digits)
    id = id * 16 + static_cast<std::uint32_t>(h);
  if (*p != '#' || (id_digits != 3 && id_digits != 8))
    return *error = "identifier must be 3 or 8 hex digits followed by '#'", false;
  ++p;
  CanFrame& f = out->frame;
  if (id_digits == 8) {
    if (id & kErrFlag) {
      f.flags |= CanFrame::kError;
      id &= 0x1FFFFFFFU;
    } else {
      f.flags |= CanFrame::kExtended;
      if (id > 0x1FFFFFFFU) return *error = "29-bit identifier out of range", false;
    }
  } else if (id > 0x7FF) {
    return *error = "11-bit identifier out of range", false;
  }
  f.id = id;
  int max_len = 8;
  if (*p == '#') {
    ++p;
    const int fl = hex_digit(*p);
    if (fl < 0 || fl > 3) return *error = "CAN FD flags must be one hex digit 0..3", false;
    ++p;
    f.flags |= CanFrame::kFd;
    if (fl & 1) f.flags |= CanFrame::kBrs;
    if (fl & 2) f.flags |= CanFrame::kEsi;
    max_len = 64;
  } else if (*p == 'R' || *p == 'r') {
    f.flags |= CanFrame::kRtr;
    ++p;
    if (*p >= '0' && *p <= '8') f.len = static_cast<std::uint8_t>(*p++ - '0');
    while (*p == ' ' || *p == '\r' || *p == '\n') ++p;
    if (*p != '\0') return *error = "junk after a remote frame", false;
    return true;
  }
  int n = 0;
  while (true) {
    if (*p == '.') {  // candump's optional byte separator
      ++p;
      continue;
    }
    const int hi = hex_digit(*p);
    if (hi < 0) break;
    const int lo = hex_digit(p[1]);
    if (lo < 0) return *error = "odd number of hex digits in the data", false;
    if (n >= max_len) return *error = "too many data bytes", false;
    f.data[n++] = static_cast<std::uint8_t>(hi * 16 + lo);
    p += 2;
  }
  if (*p == '_') {  // classic len8_dlc suffix "_C": ignored
    p += 2;
  }
  while (*p == ' ' || *p == '\r' || *p == '\n') ++p;
  if (*p != '\0' && *p != 'T' && *p != 'R')  // candump -x direction markers are allowed
    return *error = "unexpected character in the data", false;
  if (f.is_fd() && !valid_fd_length(n)) return *error = "not a valid CAN FD length", false;
  f.len = static_cast<std::uint8_t>(n);
  return true;
}

CandumpReader::CandumpReader(const std::string& path) {
  f_ = std::fopen(path.c_str(), "r");
  if (f_ == nullptr) throw std::runtime_error(path + ": cannot open candump log");
}

CandumpReader::~CandumpReader() {
  if (f_) std::fclose(f_);
}

CandumpReader::Result CandumpReader::next(LogRecord* out) {
  while (std::fgets(buf_, sizeof buf_, f_) != nullptr) {
    ++line_;
    const std::size_t len = std::strlen(buf_);
    if (len == sizeof buf_ - 1 && buf_[len - 1] != '\n') {
      int c;
      while ((c = std::fgetc(f_)) != EOF && c != '\n') {
      }
      error_ = "line too long";
      return Result::kBad;
    }
    const char* p = buf_;
    while (*p == ' ' || *p == '\t') ++p;
    if (*p == '\n' || *p == '\r' || *p == '\0') continue;  // blank line
    if (!parse_candump(buf_, out, &error_)) return Result::kBad;
    return Result::kRecord;
  }
  return Result::kEnd;
}

}  // namespace echosight::can

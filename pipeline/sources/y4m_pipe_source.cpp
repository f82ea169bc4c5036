#include "pipeline/sources/y4m_pipe_source.h"

#include <fcntl.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string_view>
#include <thread>

#include "pipeline/sources/fifo_stream.h"

namespace echosight {

namespace {

constexpr std::string_view kStreamMagic = "YUV4MPEG2";
constexpr std::string_view kFrameMagic = "FRAME";
constexpr int kMaxY4mSide = 16384;

bool starts_with(const char* line, std::size_t n, std::string_view prefix) {
  return n >= prefix.size() && std::memcmp(line, prefix.data(), prefix.size()) == 0;
}

int remaining_ms(TimeNs deadline) {
  const TimeNs left = deadline - monotonic_ns();
  return left <= 0 ? 0 : static_cast<int>(left / 1'000'000) + 1;
}

}  // namespace

bool Y4mStreamHeader::parse(const char* line, std::size_t n, Y4mStreamHeader* out, char* why,
                            std::size_t why_cap) noexcept {
  auto fail = [&](const char* fmt, auto... args) {
    if (why_cap > 0) std::snprintf(why, why_cap, fmt, args...);
    return false;
  };
  if (!starts_with(line, n, kStreamMagic) || (n > kStreamMagic.size() && line[9] != ' '))
    return fail("%s", "not a YUV4MPEG2 stream header");
  Y4mStreamHeader h;
  std::string_view rest(line + kStreamMagic.size(), n - kStreamMagic.size());
  while (!rest.empty()) {
    const std::size_t sp = rest.find(' ');
    const std::string_view tok = rest.substr(0, sp);
    rest = sp == std::string_view::npos ? std::string_view() : rest.substr(sp + 1);
    if (tok.empty()) continue;
    const int shown = static_cast<int>(std::min<std::size_t>(tok.size(), 24));
    if (tok[0] == 'W' || tok[0] == 'H') {
      long v = 0;
      bool ok = tok.size() > 1 && tok.size() <= 6;
      for (std::size_t i = 1; ok && i < tok.size(); ++i) {
        ok = tok[i] >= '0' && tok[i] <= '9';
        v = v * 10 + (tok[i] - '0');
      }
      if (!ok || v < 1 || v > kMaxY4mSide)
        return fail("bad frame %s \"%.*s\" (1 to %d)", tok[0] == 'W' ? "width" : "height", shown,
                    tok.data(), kMaxY4mSide);
      (tok[0] == 'W' ? h.width : h.height) = static_cast<int>(v);
    } else if (tok[0] == 'C') {
      const std::string_view c = tok.substr(1);
      if (c.empty() || c.size() >= sizeof h.colour)
        return fail("bad colour space \"%.*s\"", shown, tok.data());
      std::memcpy(h.colour, c.data(), c.size());
      h.colour[c.size()] = '\0';
    }
    // F (rate), I (interlacing), A (aspect) and X (extensions) do not change the layout.
  }
  if (h.width == 0 || h.height == 0) return fail("%s", "the stream header gives no W and H");
  const std::size_t w = static_cast<std::size_t>(h.width), hh = static_cast<std::size_t>(h.height);
  const std::size_t w2 = (w + 1) / 2, h2 = (hh + 1) / 2;
  const std::string_view c(h.colour);
  h.luma_bytes = w * hh;
  if (c == "mono")
    h.chroma_bytes = 0;
  else if (c == "420jpeg" || c == "420paldv" || c == "420mpeg2" || c == "420")
    h.chroma_bytes = 2 * w2 * h2;
  else if (c == "411")
    h.chroma_bytes = 2 * ((w + 3) / 4) * hh;
  else if (c == "422")
    h.chroma_bytes = 2 * w2 * hh;
  else if (c == "444")
    h.chroma_bytes = 2 * w * hh;
  else if (c == "444alpha")
    h.chroma_bytes = 3 * w * hh;
  else
    return fail(
        "colour space C%s is not an 8-bit one this reader knows (mono, 420jpeg, "
        "420paldv, 420mpeg2, 420, 411, 422, 444, 444alpha)",
        h.colour);
  *out = h;
  return true;
}

Y4mPipeSource::Y4mPipeSource(const std::string& fifo, int width, int height, double reconnect_s)
    : path_(fifo), width_(width), height_(height), reconnect_ns_(ns_from_seconds(reconnect_s)) {
  fd_ = ::open(fifo.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd_ < 0)
    throw std::runtime_error(fifo + ": cannot open the pipe for reading: " + std::strerror(errno));
  const TimeNs deadline = monotonic_ns() + reconnect_ns_;
  auto fail = [&](const std::string& why) {
    ::close(fd_);
    fd_ = -1;
    throw std::runtime_error(fifo + ": " + why);
  };
  for (;;) {
    const Line l = take_line(monotonic_ns() + 20'000'000);
    if (l == Line::kDone) break;
    if (l == Line::kTooLong)
      fail("not a YUV4MPEG2 stream (no header line in its first " + std::to_string(kMaxLine) +
           " bytes); for another format set frames.stream_decoder = \"ffmpeg\"");
    if (monotonic_ns() > deadline)
      fail("no video stream on the pipe within " + std::to_string(reconnect_s) +
           " s (is its writer running?)");
    // Before any writer opens the pipe a read sees end-of-file: wait for one.
    if (l == Line::kEof) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  std::string first(line_, std::min<std::size_t>(line_n_, 40));
  for (char& ch : first)
    if (ch < 0x20 || ch > 0x7e) ch = '?';
  char why[256];
  const bool ok = Y4mStreamHeader::parse(line_, line_n_, &stream_, why, sizeof why);
  line_n_ = 0;
  if (!ok)
    fail(std::string(why) + " (the stream begins \"" + first +
         "\"); for another format set frames.stream_decoder = \"ffmpeg\"");
  if (width_ <= 0 || height_ <= 0) {
    width_ = stream_.width;
    height_ = stream_.height;
  }
  frame_ = std::make_unique<std::uint8_t[]>(static_cast<std::size_t>(width_) * height_);
  state_ = State::kFrameHeader;
}

Y4mPipeSource::~Y4mPipeSource() {
  if (fd_ >= 0) ::close(fd_);
}

std::vector<std::pair<std::string, std::uint64_t>> Y4mPipeSource::source_counters() const {
  return {{"stream_stale_frames", stale_.load(std::memory_order_relaxed)},
          {"stream_breaks", breaks_.load(std::memory_order_relaxed)},
          {"stream_reopens", reopens_.load(std::memory_order_relaxed)},
          {"stream_bad_headers", bad_headers_.load(std::memory_order_relaxed)}};
}

Y4mPipeSource::Fill Y4mPipeSource::fill(int timeout_ms) noexcept {
  if (in_begin_ == in_end_) {
    in_begin_ = in_end_ = 0;
  } else if (in_end_ == kInSize) {
    std::memmove(in_, in_ + in_begin_, in_end_ - in_begin_);
    in_end_ -= in_begin_;
    in_begin_ = 0;
  }
  if (timeout_ms > 0) {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, timeout_ms) <= 0) return Fill::kNone;
  }
  const ssize_t n = ::read(fd_, in_ + in_end_, kInSize - in_end_);
  if (n > 0) {
    in_end_ += static_cast<std::size_t>(n);
    return Fill::kData;
  }
  if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) return Fill::kNone;
  return Fill::kEof;  // every writer gone (or a read error: the same for this stream)
}

std::size_t Y4mPipeSource::pending() const noexcept {
  int in_pipe = 0;
  if (::ioctl(fd_, FIONREAD, &in_pipe) != 0) in_pipe = 1;  // unknown: assume waiting bytes
  return (in_end_ - in_begin_) + static_cast<std::size_t>(std::max(in_pipe, 0));
}

Y4mPipeSource::Line Y4mPipeSource::take_line(TimeNs deadline) noexcept {
  for (;;) {
    while (in_begin_ < in_end_) {
      const char c = static_cast<char>(in_[in_begin_++]);
      if (c == '\n') {
        if (line_overflow_) {
          line_overflow_ = false;
          line_n_ = 0;
          return Line::kTooLong;
        }
        return Line::kDone;
      }
      if (line_n_ < kMaxLine)
        line_[line_n_++] = c;
      else
        line_overflow_ = true;
    }
    if (line_overflow_ && line_n_ >= kMaxLine) {
      // A line this long is no header: report it now, not after a newline that may never come.
      line_overflow_ = false;
      line_n_ = 0;
      return Line::kTooLong;
    }
    const Fill f = fill(remaining_ms(deadline));
    if (f == Fill::kNone) return Line::kWait;
    if (f == Fill::kEof) return Line::kEof;
  }
}

bool Y4mPipeSource::take_payload(std::uint8_t* dst, std::size_t need, TimeNs deadline,
                                 bool* eof) noexcept {
  *eof = false;
  while (got_ < need) {
    const std::size_t buffered = in_end_ - in_begin_;
    if (buffered > 0) {
      const std::size_t k = std::min(buffered, need - got_);
      if (dst) std::memcpy(dst + got_, in_ + in_begin_, k);
      in_begin_ += k;
      got_ += k;
      continue;
    }
    // Straight from the pipe: into the frame, or (dropped bytes) into the scratch buffer.
    std::uint8_t* to = dst ? dst + got_ : skip_;
    const std::size_t want = dst ? need - got_ : std::min(need - got_, sizeof skip_);
    ssize_t n = ::read(fd_, to, want);
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) {
      const int ms = remaining_ms(deadline);
      pollfd p{fd_, POLLIN, 0};
      if (ms == 0 || ::poll(&p, 1, ms) <= 0) return false;
      continue;
    }
    if (n <= 0) {
      *eof = true;
      return false;
    }
    got_ += static_cast<std::size_t>(n);
  }
  return true;
}

void Y4mPipeSource::enter_broken() noexcept {
  state_ = State::kBroken;
  broken_since_ns_ = monotonic_ns();
  breaks_.fetch_add(1, std::memory_order_relaxed);
  in_begin_ = in_end_ = 0;
  line_n_ = 0;
  line_overflow_ = false;
  frame_started_ = false;
  got_ = 0;
}

bool Y4mPipeSource::bad_header(FrameInfo* info) noexcept {
  frame_started_ = false;
  if (in_bad_stretch_) return false;
  in_bad_stretch_ = true;
  bad_headers_.fetch_add(1, std::memory_order_relaxed);
  info->source_index = index_;
  info->t_capture_ns = monotonic_ns();
  info->reject = FrameReject::kCorrupt;
  return true;
}

FrameSource::ReadResult Y4mPipeSource::read(std::uint8_t* dst, FrameInfo* info) noexcept {
  const TimeNs deadline = monotonic_ns() + 100'000'000;
  for (;;) {
    // A stream of garbage (bytes that never make a header) must not hold the grabber.
    if (monotonic_ns() > deadline) return ReadResult::kRetry;
    switch (state_) {
      case State::kBroken: {
        // A new writer opens the pipe and starts with its own stream header.
        if (fifo_writer(fd_) == FifoWriter::kConnected) {
          state_ = State::kStreamHeader;
          continue;
        }
        drain_dead_writer(fd_);
        if (monotonic_ns() - broken_since_ns_ > reconnect_ns_) return ReadResult::kEnd;
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
        return ReadResult::kRetry;
      }
      case State::kStreamHeader: {
        const Line l = take_line(deadline);
        if (l == Line::kWait) return ReadResult::kRetry;
        if (l == Line::kEof) {
          enter_broken();
          return ReadResult::kRetry;
        }
        Y4mStreamHeader h;
        if (l == Line::kTooLong || !Y4mStreamHeader::parse(line_, line_n_, &h, nullptr, 0)) {
          line_n_ = 0;
          if (bad_header(info)) return ReadResult::kRejected;
          continue;
        }
        line_n_ = 0;
        stream_ = h;
        in_bad_stretch_ = false;
        reopens_.fetch_add(1, std::memory_order_relaxed);
        broken_since_ns_ = 0;
        state_ = State::kFrameHeader;
        continue;
      }
      case State::kFrameHeader: {
        if (!frame_started_) {
          // The frame's first bytes fix its stamp: polled for (their arrival), or already
          // waiting (then only a short, known window since the last frame makes them usable).
          const TimeNs asked = monotonic_ns();
          const std::size_t p = pending();
          if (p == 0) {
            const Fill f = fill(remaining_ms(deadline));
            if (f == Fill::kNone) return ReadResult::kRetry;
            if (f == Fill::kEof) {
              enter_broken();
              return ReadResult::kRetry;
            }
            arrival_ns_ = monotonic_ns();
            frame_stale_ = false;
          } else {
            arrival_ns_ = asked;
            frame_stale_ =
                frame_waited_in_pipe(asked, last_read_ns_, next_is_backlog_, p, stream_.luma_bytes);
          }
          frame_started_ = true;
        }
        const Line l = take_line(deadline);
        if (l == Line::kWait) return ReadResult::kRetry;
        if (l == Line::kEof) {
          enter_broken();
          return ReadResult::kRetry;
        }
        const bool is_frame = l == Line::kDone && starts_with(line_, line_n_, kFrameMagic);
        const bool is_stream = l == Line::kDone && starts_with(line_, line_n_, kStreamMagic);
        Y4mStreamHeader h;
        if (is_stream && Y4mStreamHeader::parse(line_, line_n_, &h, nullptr, 0)) {
          // A new writer took over without the reader seeing the old one go. Its header's
          // arrival stands for its first frame's.
          line_n_ = 0;
          stream_ = h;
          reopens_.fetch_add(1, std::memory_order_relaxed);
          continue;
        }
        line_n_ = 0;
        if (!is_frame) {
          if (bad_header(info)) return ReadResult::kRejected;
          continue;
        }
        in_bad_stretch_ = false;
        frame_wrong_size_ = stream_.width != width_ || stream_.height != height_;
        got_ = 0;
        state_ = State::kLuma;
        continue;
      }
      case State::kLuma: {
        bool eof = false;
        if (!take_payload(frame_wrong_size_ ? nullptr : frame_.get(), stream_.luma_bytes, deadline,
                          &eof)) {
          if (!eof) return ReadResult::kRetry;
          enter_broken();
          return ReadResult::kRetry;
        }
        got_ = 0;
        state_ = State::kChroma;
        continue;
      }
      case State::kChroma: {
        bool eof = false;
        if (!take_payload(nullptr, stream_.chroma_bytes, deadline, &eof)) {
          if (!eof) return ReadResult::kRetry;
          enter_broken();
          return ReadResult::kRetry;
        }
        got_ = 0;
        state_ = State::kFrameHeader;
        frame_started_ = false;
        last_read_ns_ = monotonic_ns();
        // Bytes of the next frame here already arrived while this one was read, at a time
        // nobody saw.
        next_is_backlog_ = pending() > 0;
        info->source_index = index_++;
        info->t_capture_ns = arrival_ns_;
        if (frame_stale_) {
          stale_.fetch_add(1, std::memory_order_relaxed);
          info->reject = FrameReject::kStaleInPipe;
          return ReadResult::kRejected;
        }
        if (frame_wrong_size_) {
          info->reject = FrameReject::kBadSize;
          return ReadResult::kRejected;
        }
        std::memcpy(dst, frame_.get(), static_cast<std::size_t>(width_) * height_);
        info->reject = FrameReject::kNone;
        return ReadResult::kFrame;
      }
    }
  }
}

}  // namespace echosight

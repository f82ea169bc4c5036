#pragma once
// Y4mStream: writes grey frames as a YUV4MPEG2 stream (`C mono`, what FFmpeg's yuv4mpegpipe
// demuxer and so OpenCV's VideoCapture read) to a regular file or a named pipe (FIFO).
// On a FIFO it behaves like a capture device's output: it connects only while a reader is
// there (open with O_NONBLOCK, retried per frame), a frame written while none is counts as
// lost, and a reader that goes away (EPIPE) is waited for again, with a fresh header for the
// next one. Writes never wait for a slow reader: the pipe is enlarged to hold a few frames,
// and a frame it has no room for is dropped (counted), as a capture device's ring would.
// Header: "YUV4MPEG2 W<w> H<h> F<num>:<den> Ip A1:1 Cmono"; each frame "FRAME\n" +
// w*h bytes. SIGPIPE must be ignored by the process (the constructor does it).
#include <cstdint>
#include <string>

namespace echosight {

class Y4mStream {
 public:
  // Throws std::runtime_error naming the path if a regular file cannot be created.
  Y4mStream(const std::string& path, int width, int height, double fps);
  ~Y4mStream();
  Y4mStream(const Y4mStream&) = delete;
  Y4mStream& operator=(const Y4mStream&) = delete;

  bool is_pipe() const { return pipe_; }
  // False if nobody was reading (a FIFO) or the reader went away during the write.
  bool write_frame(const std::uint8_t* grey);
  // A torn frame: the first `bytes` of it, then the connection closed (the next write_frame
  // reconnects). What a capture link that drops out mid-frame delivers.
  void write_torn_frame(const std::uint8_t* grey, std::size_t bytes);
  void disconnect();

  std::uint64_t written() const { return written_; }
  std::uint64_t lost_no_reader() const { return lost_; }
  std::uint64_t connects() const { return connects_; }
  std::uint64_t dropped_reader_behind() const { return dropped_full_; }

 private:
  bool connect();
  bool reader_gone() const;
  bool write_all(const void* p, std::size_t n);

  std::string path_;
  int width_, height_;
  std::string header_;
  bool pipe_ = false;
  int fd_ = -1;
  long capacity_ = 0;  // the pipe's buffer, bytes
  std::uint64_t written_ = 0, lost_ = 0, connects_ = 0, dropped_full_ = 0;
};

}  // namespace echosight

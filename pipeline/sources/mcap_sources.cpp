#include "pipeline/sources/mcap_sources.h"

#include <cstring>
#include <stdexcept>

#include "pipeline/mcap/ros2_messages.h"

namespace echosight {

namespace {

// Opens the file, learns its channels up to the topic's first message and returns the
// reader at the top of the file, the channel id and that first message's log time.
std::unique_ptr<mcap::McapReader> open_channel(const std::string& path, const char* topic,
                                               std::uint16_t* channel,
                                               std::optional<TimeNs>* first_t,
                                               mcap::MessageView* first) {
  auto r = std::make_unique<mcap::McapReader>(path);
  mcap::MessageView m;
  while (r->next(&m)) {
    const mcap::ChannelInfo* c = r->channel(topic);
    if (c && m.channel == c->id) {
      *channel = c->id;
      *first_t = static_cast<TimeNs>(m.log_time);
      if (first) *first = m;
      return r;
    }
  }
  throw std::runtime_error("recording " + path + ": no message on " + topic +
                           (r->damage().empty() ? std::string(" (not an echosight recording?)")
                                                : " before the damage: " + r->damage()));
}

std::string reason(const mcap::McapReader& r) { return r.complete() ? std::string() : r.damage(); }

}  // namespace

McapFrameSource::McapFrameSource(const std::string& path, int width, int height)
    : path_(path), width_(width), height_(height) {
  mcap::MessageView first;
  auto probe = open_channel(path, kMcapFramesTopic, &channel_, &first_t_, &first);
  mcap::ImageView img;
  const char* why = "";
  if (!mcap::decode_image(first.data, first.size, &img, &why))
    throw std::runtime_error("recording " + path + ": first frame: " + why);
  if (img.encoding != "mono8" || static_cast<int>(img.width) != width ||
      static_cast<int>(img.height) != height)
    throw std::runtime_error("recording " + path + ": frames are " + std::to_string(img.width) +
                             "x" + std::to_string(img.height) + " " + std::string(img.encoding) +
                             ", the config's fan wants " + std::to_string(width) + "x" +
                             std::to_string(height) + " mono8");
  reader_ = std::make_unique<mcap::McapReader>(path);
}

std::vector<std::pair<std::string, std::uint64_t>> McapFrameSource::source_counters() const {
  return {{"mcap_frames", frames_},
          {"mcap_malformed", malformed_},
          {"mcap_chunks", reader_->chunks_read()},
          {"mcap_damaged", reader_->complete() || reader_->damage().empty() ? 0u : 1u}};
}

std::string McapFrameSource::end_reason() const { return reason(*reader_); }

FrameSource::ReadResult McapFrameSource::read(std::uint8_t* dst, FrameInfo* info) noexcept {
  mcap::MessageView m;
  while (reader_->next(&m)) {
    if (m.channel != channel_) continue;
    info->source_index = m.sequence;
    info->t_capture_ns = static_cast<TimeNs>(m.log_time) + shift_ns_;
    mcap::ImageView img;
    const char* why = "";
    if (!mcap::decode_image(m.data, m.size, &img, &why) || img.encoding != "mono8") {
      ++malformed_;
      info->reject = FrameReject::kCorrupt;
      return ReadResult::kRejected;
    }
    if (static_cast<int>(img.width) != width_ || static_cast<int>(img.height) != height_) {
      ++malformed_;
      info->reject = FrameReject::kBadSize;
      return ReadResult::kRejected;
    }
    for (int y = 0; y < height_; ++y)
      std::memcpy(dst + static_cast<std::size_t>(y) * static_cast<std::size_t>(width_),
                  img.data + static_cast<std::size_t>(y) * img.step,
                  static_cast<std::size_t>(width_));
    ++frames_;
    return ReadResult::kFrame;
  }
  return ReadResult::kEnd;
}

McapPoseSource::McapPoseSource(const std::string& path) : path_(path) {
  auto probe = open_channel(path, kMcapPosesTopic, &channel_, &first_t_, nullptr);
  reader_ = std::make_unique<mcap::McapReader>(path);
}

std::vector<std::pair<std::string, std::uint64_t>> McapPoseSource::source_counters() const {
  return {{"mcap_poses", poses_},
          {"mcap_malformed", malformed_},
          {"mcap_damaged", reader_->complete() || reader_->damage().empty() ? 0u : 1u}};
}

std::string McapPoseSource::end_reason() const { return reason(*reader_); }

PoseSource::ReadResult McapPoseSource::read(PoseSample* out, PoseReject* why,
                                            std::uint64_t* where) noexcept {
  mcap::MessageView m;
  while (reader_->next(&m)) {
    if (m.channel != channel_) continue;
    *where = index_++;
    mcap::PoseView p;
    const char* what = "";
    if (!mcap::decode_pose_stamped(m.data, m.size, &p, &what)) {
      ++malformed_;
      *why = PoseReject::kMalformed;
      return ReadResult::kRejected;
    }
    out->t_sample_ns = static_cast<TimeNs>(m.log_time) + shift_ns_;
    out->seq = m.sequence;
    for (int i = 0; i < 3; ++i) out->position_m[i] = p.position_m[i];
    for (int i = 0; i < 4; ++i) out->orientation_xyzw[i] = p.xyzw[i];
    ++poses_;
    return ReadResult::kPose;
  }
  return ReadResult::kEnd;
}

}  // namespace echosight

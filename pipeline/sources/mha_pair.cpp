#include "pipeline/sources/mha_pair.h"

#include <algorithm>
#include <cstdio>
#include <stdexcept>

namespace echosight {

namespace {

std::string pair_seconds_range(double a, double b) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "%.6f .. %.6f s", a, b);
  return buf;
}

bool pair_usable(const MhaSequence& seq, std::size_t i, const MhaPoseOptions& o) {
  if (seq.transform_lookup(i, o.tool).state != MhaTransform::State::kOk) return false;
  return o.reference.empty() ||
         seq.transform_lookup(i, o.reference).state == MhaTransform::State::kOk;
}

// The frames of `seq` that `usable` keeps: how many, and the span of their timestamps.
template <typename Usable>
std::size_t usable_span(const MhaSequence& seq, Usable&& usable, double* first_s, double* last_s) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < seq.frame_count(); ++i) {
    if (!usable(i)) continue;
    const double t = seq.timestamp(i);
    *first_s = n ? std::min(*first_s, t) : t;
    *last_s = n ? std::max(*last_s, t) : t;
    ++n;
  }
  return n;
}

}  // namespace

MhaPairSummary check_mha_pair(const MhaSequence& video, const MhaSequence& tracker,
                              const MhaPoseOptions& poses) {
  if (!video.has_images())
    throw std::runtime_error(video.path() +
                             ": the video buffer has no images (DimSize 0 0 N is a tracker "
                             "buffer; are the video and tracker files swapped?)");
  MhaPairSummary s;
  s.video_frames = usable_span(
      video, [&](std::size_t i) { return video.image_ok(i); }, &s.video_first_s, &s.video_last_s);
  if (s.video_frames == 0)
    throw std::runtime_error(video.path() + ": the video buffer has no frame with ImageStatus OK");

  // The names first: MhaPoseSource's message lists the transforms the file does have.
  (void)MhaPoseSource(tracker, poses);
  s.tracker_frames = tracker.frame_count();
  s.tracker_usable = usable_span(
      tracker, [&](std::size_t i) { return pair_usable(tracker, i, poses); }, &s.tracker_first_s,
      &s.tracker_last_s);
  if (s.tracker_usable == 0)
    throw std::runtime_error(tracker.path() + ": the tracker buffer has no frame where " +
                             poses.tool +
                             (poses.reference.empty() ? "" : " and " + poses.reference) +
                             " are usable (every one INVALID, malformed or missing)");
  const double a = std::max(s.video_first_s, s.tracker_first_s);
  const double b = std::min(s.video_last_s, s.tracker_last_s);
  if (b < a)
    throw std::runtime_error(
        video.path() + " and " + tracker.path() + ": the time ranges do not overlap (video " +
        pair_seconds_range(s.video_first_s, s.video_last_s) + ", tracker " +
        pair_seconds_range(s.tracker_first_s, s.tracker_last_s) +
        "): the two buffers of a pair are stamped on PLUS's one clock, so these are not one "
        "recording");
  s.overlap_s = b - a;
  return s;
}

std::string describe_mha_pair(const MhaPairSummary& s) {
  char buf[320];
  std::snprintf(buf, sizeof buf,
                "video %zu frames %s, tracker %zu samples (%zu usable) %s, overlap %.3f s",
                s.video_frames, pair_seconds_range(s.video_first_s, s.video_last_s).c_str(),
                s.tracker_frames, s.tracker_usable,
                pair_seconds_range(s.tracker_first_s, s.tracker_last_s).c_str(), s.overlap_s);
  return buf;
}

}  // namespace echosight

#include "pipeline/sources/frame_source.h"

namespace echosight {

const char* frame_reject_name(FrameReject r) {
  switch (r) {
    case FrameReject::kNone:
      return "none";
    case FrameReject::kBadSize:
      return "bad_size";
    case FrameReject::kBadType:
      return "bad_type";
    case FrameReject::kCorrupt:
      return "corrupt";
    case FrameReject::kBadTimestamp:
      return "bad_timestamp";
    case FrameReject::kNoFrameSync:
      return "no_frame_sync";
    case FrameReject::kStaleInPipe:
      return "stale_in_pipe";
    case FrameReject::kCount:
      break;
  }
  return "unknown";
}

}  // namespace echosight

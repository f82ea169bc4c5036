#include "pipeline/sources/pose_source.h"

namespace echosight {

const char* pose_reject_name(PoseReject r) {
  switch (r) {
    case PoseReject::kNone:
      return "none";
    case PoseReject::kMalformed:
      return "malformed";
    case PoseReject::kInvalid:
      return "invalid";
    case PoseReject::kNonFinite:
      return "non_finite";
    case PoseReject::kBadQuaternion:
      return "bad_quaternion";
    case PoseReject::kOutOfOrder:
      return "out_of_order";
    case PoseReject::kDuplicate:
      return "duplicate";
    case PoseReject::kCount:
      break;
  }
  return "unknown";
}

}  // namespace echosight

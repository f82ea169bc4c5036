// Fuzz target: MCAP recordings given to replay (pipeline/mcap/mcap_reader.h and the ROS 2
// message decoders the mcap sources use). A reader that stops with damage() set is the expected
// answer to a broken file; a crash, a hang or a read out of bounds is a finding.
#include <cstdint>

#include "pipeline/mcap/mcap_reader.h"
#include "pipeline/mcap/ros2_messages.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  echosight::mcap::McapReader r(data, size);
  echosight::mcap::MessageView m;
  volatile std::uint64_t sum = 0;  // the decoded bytes are read, so a bad bound shows
  for (int i = 0; i < 100000 && r.next(&m); ++i) {
    echosight::mcap::ImageView img;
    echosight::mcap::PoseView pose;
    const char* why = "";
    if (echosight::mcap::decode_image(m.data, m.size, &img, &why))
      for (std::uint32_t k = 0; k < img.size; k += 97) sum = sum + img.data[k];
    if (echosight::mcap::decode_pose_stamped(m.data, m.size, &pose, &why))
      sum = sum + static_cast<std::uint64_t>(pose.stamp_ns);
  }
  return 0;
}

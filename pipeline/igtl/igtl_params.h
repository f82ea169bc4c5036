#pragma once
// IgtlParams: the `[igtl]` table (docs/config.md): the OpenIGTLink server for 3D Slicer, off by
// default. It serves what PlusServer serves: the live fan image (IMAGE), the probe pose
// (TRANSFORM) and the map (POLYDATA), to every client that connects.
#include <string>

namespace echosight {

struct IgtlParams {
  bool enabled = false;
  std::string bind = "0.0.0.0";   // the address to listen on ("127.0.0.1": this machine only)
  int port = 18944;               // OpenIGTLink's registered port; 0: any free one (logged)
  double image_rate_hz = 30;      // IMAGE messages per second at most (0: none)
  double cloud_period_s = 1.0;    // a POLYDATA of the map this often (0: none)
  int cloud_max_points = 100000;  // a larger map is sent at an even stride
  int max_clients = 4;            // more are refused (counted)
  double client_buffer_mib = 16;  // per client: a client this far behind is dropped (stalled)
  int frame_buffers = 4;          // frame copies waiting for the server
  std::string image_name = "Image_Reference";       // IMAGE device name (PlusServer's)
  std::string transform_name = "ProbeToReference";  // TRANSFORM device name
  std::string cloud_name = "echosight_map";         // POLYDATA device name
};

}  // namespace echosight

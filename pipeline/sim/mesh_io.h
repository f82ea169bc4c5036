#pragma once
// Mesh files for the simulator's scene: STL (ASCII and binary), Wavefront OBJ and PLY (ASCII
// and binary little-endian), read into a TriangleMesh with one part label per face
// (docs/file-formats.md, "Scene meshes").
//
// Labels: PLY: a face property `label` (any integer type, 0..255). OBJ: the current group
// (`g`), object (`o`) or material (`usemtl`), whichever came last; STL ASCII: the `solid` name.
// A name maps to a label by, in order: MeshLoadOptions::group_labels, a part name
// (part_label_name(): body, wing, tail, engine, hull, deck, superstructure, funnel, ...), the
// forms "label_N" / "N"; anything else (and binary STL, and files without groups) gets
// default_label.
//
// Errors: MeshError, whose message names the file and where: "path:LINE: ..." for text,
// "path: byte OFFSET: ..." for binary, e.g. "plane.stl: byte 84: header says 12 triangles
// (684 bytes), the file has 534". Checked: empty files, short or long binary bodies against the
// header's counts, missing vertices, face indices out of range, non-finite coordinates or
// normals (NaN normals), faces with fewer than 3 vertices, labels outside 0..255, files with no
// triangles, unsupported formats (big-endian PLY).
//
// Contract: start-up only (allocates, throws); reads the whole file at once.
#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "pipeline/sim/triangle_mesh.h"

namespace echosight {

class MeshError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct MeshLoadOptions {
  std::uint8_t default_label = 0;
  // Group / material / solid name -> label, checked before the built-in names.
  std::vector<std::pair<std::string, std::uint8_t>> group_labels;
};

// By extension (.stl, .obj, .ply; case-insensitive).
TriangleMesh load_mesh(const std::string& path, const MeshLoadOptions& options = {});
TriangleMesh load_stl(const std::string& path, const MeshLoadOptions& options = {});
TriangleMesh load_obj(const std::string& path, const MeshLoadOptions& options = {});
TriangleMesh load_ply(const std::string& path, const MeshLoadOptions& options = {});

// The label a group name maps to (see above); default_label when it maps to none.
std::uint8_t label_for_group(const std::string& name, const MeshLoadOptions& options);

}  // namespace echosight

// Scene mesh files: STL (ASCII, binary), OBJ and PLY (ASCII, binary little-endian) load into the
// same triangles with their part labels; broken files (written here, next to the good ones) fail
// with a MeshError that names the file and the line or byte offset.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>

#include "pipeline/sim/mesh_io.h"
#include "pipeline/sim/scene_objects.h"

using namespace echosight;

namespace {

std::string dir() {
  static const std::string d = [] {
    const auto p = std::filesystem::temp_directory_path() /
                   ("echosight_mesh_io_" + std::to_string(::getpid()));
    std::filesystem::create_directories(p);
    return p.string();
  }();
  return d;
}

std::string write(const std::string& name, const std::string& bytes) {
  const std::string path = dir() + "/" + name;
  std::ofstream(path, std::ios::binary) << bytes;
  return path;
}

template <class T>
void put(std::string* s, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  s->append(b, sizeof(T));
}

// A unit tetrahedron: 4 vertices, 4 outward faces.
const double kV[4][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
const int kF[4][3] = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};

std::string binary_stl(int faces, int claimed, float nan_normal_at = -1) {
  std::string s(80, ' ');
  put<std::uint32_t>(&s, static_cast<std::uint32_t>(claimed));
  for (int f = 0; f < faces; ++f) {
    const float n = f == nan_normal_at ? std::numeric_limits<float>::quiet_NaN() : 0.0f;
    put(&s, n), put(&s, 0.0f), put(&s, 1.0f);
    for (int k = 0; k < 3; ++k)
      for (int c = 0; c < 3; ++c) put(&s, static_cast<float>(kV[kF[f % 4][k]][c]));
    put<std::uint16_t>(&s, 0);
  }
  return s;
}

std::string ascii_stl(const std::string& normal0 = "0 0 1", bool drop_vertex = false) {
  std::string s = "solid wing\n";
  for (int f = 0; f < 4; ++f) {
    s += "  facet normal " + (f == 0 ? normal0 : std::string("0 0 1")) + "\n    outer loop\n";
    for (int k = 0; k < 3; ++k) {
      if (drop_vertex && f == 2 && k == 2) continue;
      s += "      vertex " + std::to_string(kV[kF[f][k]][0]) + " " +
           std::to_string(kV[kF[f][k]][1]) + " " + std::to_string(kV[kF[f][k]][2]) + "\n";
    }
    s += "    endloop\n  endfacet\n";
  }
  return s + "endsolid wing\n";
}

std::string obj_text() {
  std::string s = "# tetra\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvn 0 0 1\n";
  s += "g body\nf 1//1 3//1 2//1\nf 1/1/1 2/1/1 4/1/1\nusemtl engine\nf -4 -1 -2\ng label_7\nf 2 3 "
       "4\n";
  return s;
}

std::string ply_header(const std::string& format, int nv, int nf, bool label) {
  std::string h = "ply\nformat " + format + " 1.0\ncomment made by sim_mesh_io_test\n";
  h += "element vertex " + std::to_string(nv) +
       "\nproperty float x\nproperty float y\nproperty float z\n";
  h += "element face " + std::to_string(nf) + "\nproperty list uchar int vertex_indices\n";
  if (label) h += "property uchar label\n";
  return h + "end_header\n";
}

std::string ply_ascii(int claimed_faces = 4, int bad_index = -1) {
  std::string s = ply_header("ascii", 4, claimed_faces, true);
  for (const auto& v : kV)
    s += std::to_string(v[0]) + " " + std::to_string(v[1]) + " " + std::to_string(v[2]) + "\n";
  for (int f = 0; f < 4; ++f)
    s += "3 " + std::to_string(kF[f][0]) + " " + std::to_string(kF[f][1]) + " " +
         std::to_string(f == 3 && bad_index >= 0 ? bad_index : kF[f][2]) + " " +
         std::to_string(f + 1) + "\n";
  return s;
}

std::string ply_binary(int claimed_faces = 4, int faces = 4, bool nan_vertex = false) {
  std::string s = ply_header("binary_little_endian", 4, claimed_faces, true);
  for (int i = 0; i < 4; ++i)
    for (int c = 0; c < 3; ++c)
      put(&s, nan_vertex && i == 2 ? std::numeric_limits<float>::quiet_NaN()
                                   : static_cast<float>(kV[i][c]));
  for (int f = 0; f < faces; ++f) {
    put<std::uint8_t>(&s, 3);
    for (int k = 0; k < 3; ++k) put<std::int32_t>(&s, kF[f][k]);
    put<std::uint8_t>(&s, static_cast<std::uint8_t>(f + 1));
  }
  return s;
}

// Surface area and signed volume: the same solid whatever the file format.
void expect_tetra(const TriangleMesh& m) {
  ASSERT_EQ(m.faces.size(), 4u);
  ASSERT_EQ(m.labels.size(), 4u);
  double vol = 0;
  for (const auto& f : m.faces)
    vol += m.vertices[f[0]].dot(m.vertices[f[1]].cross(m.vertices[f[2]])) / 6.0;
  EXPECT_NEAR(vol, 1.0 / 6.0, 1e-6);
}

std::string error_of(const std::string& path) {
  try {
    load_mesh(path);
  } catch (const MeshError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(SimMeshIo, GoodFilesInEveryFormatGiveTheSameSolid) {
  expect_tetra(load_mesh(write("t_bin.stl", binary_stl(4, 4))));
  const TriangleMesh a = load_mesh(write("t_ascii.stl", ascii_stl()));
  expect_tetra(a);
  EXPECT_EQ(a.labels[0], kLabelWing);  // "solid wing"
  // A binary STL whose header starts with "solid" is still read as binary.
  std::string tricky = binary_stl(4, 4);
  tricky.replace(0, 5, "solid");
  expect_tetra(load_mesh(write("t_tricky.STL", tricky)));

  const TriangleMesh o = load_mesh(write("t.obj", obj_text()));
  expect_tetra(o);
  EXPECT_EQ(o.labels[0], kLabelBody);
  EXPECT_EQ(o.labels[1], kLabelBody);
  EXPECT_EQ(o.labels[2], kLabelEngine);  // usemtl engine
  EXPECT_EQ(o.labels[3], 7);             // g label_7

  const TriangleMesh pa = load_mesh(write("t_ascii.ply", ply_ascii()));
  const TriangleMesh pb = load_mesh(write("t_bin.ply", ply_binary()));
  expect_tetra(pa);
  expect_tetra(pb);
  for (int f = 0; f < 4; ++f) {
    EXPECT_EQ(pa.labels[f], f + 1);
    EXPECT_EQ(pb.labels[f], f + 1);
  }
}

TEST(SimMeshIo, PolygonsAreFanTriangulatedAndGroupMapsOverride) {
  MeshLoadOptions opt;
  opt.default_label = 9;
  opt.group_labels = {{"Fuselage", kLabelBody}};
  const TriangleMesh m = load_mesh(
      write("quad.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\ng fuselage\nf 1 2 3\n"),
      opt);
  ASSERT_EQ(m.faces.size(), 3u);
  EXPECT_EQ(m.labels[0], 9);
  EXPECT_EQ(m.labels[2], kLabelBody);
  EXPECT_EQ(label_for_group("superstructure", {}), kLabelSuperstructure);
  EXPECT_EQ(label_for_group("ship", {}), kLabelHull);
  EXPECT_EQ(label_for_group("12", {}), 12);
  EXPECT_EQ(label_for_group("whatever", {}), 0);
}

TEST(SimMeshIo, BrokenFilesNameTheFileAndWhere) {
  struct Case {
    std::string name, bytes, expect;
  };
  const Case cases[] = {
      {"empty.stl", "", "empty file"},
      {"empty.ply", "", "empty file"},
      {"empty.obj", "", "empty file"},
      // Binary STL: the header claims more (or fewer) triangles than the body holds.
      {"short.stl", binary_stl(3, 4),
       "byte 80: header says 4 triangles (284 bytes), the file has 234"},
      {"long.stl", binary_stl(4, 3), "header says 3 triangles"},
      {"nan_normal.stl", binary_stl(4, 4, 2), "byte 184: triangle 2: normal is not finite"},
      {"nan_normal_ascii.stl", ascii_stl("nan 0 1"), ":2: facet normal is not finite"},
      {"missing_vertex.stl", ascii_stl("0 0 1", true),
       ":16: facet has 2 vertices (missing vertex)"},
      {"unterminated.stl", "solid x\n facet normal 0 0 1\n outer loop\n vertex 0 0 0\n",
       ":4: expected 'vertex' or 'endloop', got end of file"},
      {"no_facets.stl", "solid x\nendsolid x\n", "no triangles"},
      {"tiny.stl", "abc", "file ends inside the 84-byte binary STL header"},
      // OBJ.
      {"missing_vertex.obj", "v 0 0 0\nv 1 0 0\nf 1 2 3\n",
       ":3: face refers to vertex 3, but only 2 vertices are defined so far"},
      {"two_coords.obj", "v 0 0\n", ":1: vertex has 2 coordinates"},
      {"nan.obj", "v 0 nan 0\n", ":1: vertex is not finite"},
      {"bad_ref.obj", "v 0 0 0\nf 1 x 1\n", ":2: bad face vertex reference 'x'"},
      {"line.obj", "v 0 0 0\nv 1 0 0\nf 1 2\n", ":3: face has 2 vertices"},
      {"no_faces.obj", "v 0 0 0\n", "no triangles"},
      // PLY: counts that lie, indices out of range, NaN vertices, bad formats.
      {"lie_more.ply", ply_binary(5, 4), "file ends before face 4"},
      {"lie_less.ply", ply_binary(3, 4), "14 bytes after the last element: header lies"},
      {"lie_ascii.ply", ply_ascii(5), "file ends before face 4"},
      {"bad_index.ply", ply_ascii(4, 9), ":19: face 3 refers to vertex 9, but there are 4"},
      {"nan_vertex.ply", ply_binary(4, 4, true), "vertex 2 is not finite"},
      {"big_endian.ply", "ply\nformat binary_big_endian 1.0\nend_header\n",
       ":2: binary_big_endian PLY is not supported"},
      {"not.ply", "solid\n", ":1: not a PLY file"},
      {"no_end.ply", "ply\nformat ascii 1.0\nelement vertex 1\n", "no end_header"},
      {"no_xyz.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n",
       "element vertex lacks one of the properties x, y, z"},
      {"mesh.xyz", "1 2 3\n", "unknown mesh format '.xyz'"},
  };
  for (const Case& c : cases) {
    const std::string path = write(c.name, c.bytes);
    const std::string e = error_of(path);
    EXPECT_NE(e.find(path), std::string::npos) << c.name << ": " << e;
    EXPECT_NE(e.find(c.expect), std::string::npos) << c.name << ": got '" << e << "'";
  }
  EXPECT_NE(error_of(dir() + "/does_not_exist.stl").find("cannot open"), std::string::npos);
}

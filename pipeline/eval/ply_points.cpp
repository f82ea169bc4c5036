#include "pipeline/eval/ply_points.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace echosight {

namespace {

int type_size(const std::string& t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "float" || t == "int32" || t == "uint32" || t == "float32")
    return 4;
  if (t == "double" || t == "float64") return 8;
  return 0;
}

double read_as_double(const char* p, const std::string& t) {
  if (t == "float" || t == "float32") {
    float f;
    std::memcpy(&f, p, 4);
    return f;
  }
  if (t == "double" || t == "float64") {
    double d;
    std::memcpy(&d, p, 8);
    return d;
  }
  if (t == "uchar" || t == "uint8") return static_cast<unsigned char>(*p);
  if (t == "char" || t == "int8") return static_cast<signed char>(*p);
  if (t == "ushort" || t == "uint16") {
    std::uint16_t v;
    std::memcpy(&v, p, 2);
    return v;
  }
  if (t == "short" || t == "int16") {
    std::int16_t v;
    std::memcpy(&v, p, 2);
    return v;
  }
  if (t == "uint" || t == "uint32") {
    std::uint32_t v;
    std::memcpy(&v, p, 4);
    return v;
  }
  std::int32_t v;
  std::memcpy(&v, p, 4);
  return v;
}

}  // namespace

std::vector<TruthPoint> read_ply_points(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error(path + ": cannot open");
  auto fail = [&](const std::string& why) { throw std::runtime_error(path + ": " + why); };
  std::string line;
  if (!std::getline(f, line) || line.rfind("ply", 0) != 0) fail("not a PLY file (no 'ply' line)");
  struct Prop {
    std::string type, name;
    int offset;
  };
  std::vector<Prop> props;
  long long count = -1;
  bool in_vertex = false, binary_le = false;
  int record = 0, line_no = 1;
  while (std::getline(f, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream ls(line);
    std::string w;
    ls >> w;
    if (w == "end_header") break;
    if (w == "format") {
      std::string fmt;
      ls >> fmt;
      binary_le = fmt == "binary_little_endian";
    } else if (w == "element") {
      std::string name;
      long long n = -1;
      ls >> name >> n;
      in_vertex = name == "vertex";
      if (in_vertex) {
        if (n < 0) fail("line " + std::to_string(line_no) + ": bad vertex count");
        count = n;
      } else if (count < 0) {
        fail("line " + std::to_string(line_no) + ": elements before 'vertex' are not supported");
      }
    } else if (w == "property" && in_vertex) {
      std::string type, name;
      ls >> type >> name;
      if (type == "list") fail("line " + std::to_string(line_no) + ": list property in vertex");
      const int sz = type_size(type);
      if (sz == 0) fail("line " + std::to_string(line_no) + ": unknown type '" + type + "'");
      props.push_back({type, name, record});
      record += sz;
    }
    if (line_no > 1000) fail("header has no end_header");
  }
  if (line != "end_header") fail("header has no end_header");
  if (!binary_le) fail("only 'format binary_little_endian 1.0' is supported");
  if (count < 0) fail("no vertex element");
  const Prop *px = nullptr, *py = nullptr, *pz = nullptr, *pl = nullptr;
  for (const Prop& p : props) {
    if (p.name == "x") px = &p;
    if (p.name == "y") py = &p;
    if (p.name == "z") pz = &p;
    if (p.name == "label") pl = &p;
  }
  if (!px || !py || !pz) fail("vertex element has no x, y, z");
  std::vector<char> data(static_cast<std::size_t>(count) * record);
  f.read(data.data(), static_cast<std::streamsize>(data.size()));
  if (static_cast<std::size_t>(f.gcount()) != data.size())
    fail("truncated: header says " + std::to_string(count) + " vertices of " +
         std::to_string(record) + " bytes, data holds " + std::to_string(f.gcount()) + " bytes");
  std::vector<TruthPoint> out(static_cast<std::size_t>(count));
  for (std::size_t i = 0; i < out.size(); ++i) {
    const char* r = data.data() + i * record;
    out[i].position = Eigen::Vector3d(read_as_double(r + px->offset, px->type),
                                      read_as_double(r + py->offset, py->type),
                                      read_as_double(r + pz->offset, pz->type));
    if (!out[i].position.allFinite()) fail("vertex " + std::to_string(i) + " is not finite");
    if (pl) out[i].label = static_cast<std::uint8_t>(read_as_double(r + pl->offset, pl->type));
  }
  return out;
}

}  // namespace echosight

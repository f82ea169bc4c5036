#include "pipeline/sim/mesh_io.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>

#include "pipeline/sim/scene_objects.h"

namespace echosight {

namespace {

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string file_name(const std::string& path) { return path; }

[[noreturn]] void fail_line(const std::string& path, std::size_t line, const std::string& what) {
  throw MeshError(file_name(path) + ":" + std::to_string(line) + ": " + what);
}
[[noreturn]] void fail_byte(const std::string& path, std::size_t offset, const std::string& what) {
  throw MeshError(file_name(path) + ": byte " + std::to_string(offset) + ": " + what);
}
[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw MeshError(file_name(path) + ": " + what);
}

std::string read_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) fail(path, "cannot open");
  std::string s((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  if (f.bad()) fail(path, "read error");
  if (s.empty()) fail(path, "empty file");
  return s;
}

bool finite(const Eigen::Vector3d& v) { return v.allFinite(); }

void check_result(const std::string& path, const TriangleMesh& m) {
  if (m.faces.empty()) fail(path, "no triangles");
}

// Whitespace tokenizer over a text buffer that knows the line of each token.
class Tokens {
 public:
  Tokens(const std::string& path, const std::string& text, std::size_t pos = 0,
         std::size_t line = 1)
      : path_(path), s_(text), pos_(pos), line_(line), last_line_(line) {}
  // Next token; empty at the end of the buffer.
  std::string_view next() {
    skip();
    const std::size_t b = pos_;
    while (pos_ < s_.size() && !std::isspace(static_cast<unsigned char>(s_[pos_]))) ++pos_;
    // At the end, "where" is the last line that held anything.
    if (pos_ > b) last_line_ = line_;
    tok_line_ = pos_ > b ? line_ : last_line_;
    return std::string_view(s_).substr(b, pos_ - b);
  }
  std::string_view peek() {
    const std::size_t p = pos_, l = line_;
    const std::string_view t = next();
    pos_ = p;
    line_ = l;
    return t;
  }
  // Rest of the current line (for names), trimmed.
  std::string rest_of_line() {
    while (pos_ < s_.size() && (s_[pos_] == ' ' || s_[pos_] == '\t')) ++pos_;
    const std::size_t b = pos_;
    while (pos_ < s_.size() && s_[pos_] != '\n' && s_[pos_] != '\r') ++pos_;
    std::string r = s_.substr(b, pos_ - b);
    while (!r.empty() && std::isspace(static_cast<unsigned char>(r.back()))) r.pop_back();
    return r;
  }
  double number(const char* what) {
    const std::string_view t = next();
    if (t.empty()) fail_line(path_, tok_line_, std::string("missing ") + what + " (end of file)");
    return parse_double(t, what);
  }
  double parse_double(std::string_view t, const char* what) const {
    // strtod accepts nan/inf, which we want to see (and reject) as non-finite values.
    const std::string tmp(t);
    char* end = nullptr;
    const double v = std::strtod(tmp.c_str(), &end);
    if (end != tmp.c_str() + tmp.size())
      fail_line(path_, tok_line_,
                std::string("expected a number for ") + what + ", got '" + tmp + "'");
    return v;
  }
  long long integer(const char* what) {
    const std::string_view t = next();
    if (t.empty()) fail_line(path_, tok_line_, std::string("missing ") + what + " (end of file)");
    long long v = 0;
    const auto r = std::from_chars(t.data(), t.data() + t.size(), v);
    if (r.ec != std::errc() || r.ptr != t.data() + t.size())
      fail_line(path_, tok_line_,
                std::string("expected an integer for ") + what + ", got '" + std::string(t) + "'");
    return v;
  }
  void expect(std::string_view word) {
    const std::string_view t = next();
    if (t != word)
      fail_line(path_, tok_line_,
                "expected '" + std::string(word) + "', got " +
                    (t.empty() ? std::string("end of file") : "'" + std::string(t) + "'"));
  }
  std::size_t line() const { return tok_line_; }
  std::size_t pos() const { return pos_; }

 private:
  void skip() {
    while (pos_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[pos_]))) {
      if (s_[pos_] == '\n') ++line_;
      ++pos_;
    }
  }
  const std::string& path_;
  const std::string& s_;
  std::size_t pos_, line_, last_line_, tok_line_ = 1;
};

// ---- STL ------------------------------------------------------------------------------------

std::uint32_t le32(const char* p) {
  std::uint32_t v;
  std::memcpy(&v, p, 4);
  return v;  // little-endian host (x86-64, aarch64)
}
float lef(const char* p) {
  float v;
  std::memcpy(&v, p, 4);
  return v;
}

TriangleMesh stl_binary(const std::string& path, const std::string& s, const MeshLoadOptions& opt) {
  if (s.size() < 84)
    fail_byte(path, s.size(),
              "file ends inside the 84-byte binary STL header (" + std::to_string(s.size()) +
                  " bytes) and is not ASCII STL");
  const std::uint64_t n = le32(s.data() + 80);
  const std::uint64_t need = 84 + 50 * n;
  if (need != s.size())
    fail_byte(path, 80,
              "header says " + std::to_string(n) + " triangles (" + std::to_string(need) +
                  " bytes), the file has " + std::to_string(s.size()));
  TriangleMesh m;
  m.vertices.reserve(3 * n);
  m.faces.reserve(n);
  for (std::uint64_t i = 0; i < n; ++i) {
    const std::size_t o = 84 + 50 * i;
    const char* p = s.data() + o;
    const Eigen::Vector3d normal(lef(p), lef(p + 4), lef(p + 8));
    if (!finite(normal))
      fail_byte(path, o, "triangle " + std::to_string(i) + ": normal is not finite (NaN/inf)");
    const auto base = static_cast<std::uint32_t>(m.vertices.size());
    for (int k = 0; k < 3; ++k) {
      const char* q = p + 12 + 12 * k;
      const Eigen::Vector3d v(lef(q), lef(q + 4), lef(q + 8));
      if (!finite(v))
        fail_byte(
            path, o + 12 + 12 * k,
            "triangle " + std::to_string(i) + ": vertex " + std::to_string(k) + " is not finite");
      m.vertices.push_back(v);
    }
    m.faces.push_back({base, base + 1, base + 2});
    m.labels.push_back(opt.default_label);
  }
  check_result(path, m);
  return m;
}

TriangleMesh stl_ascii(const std::string& path, const std::string& s, const MeshLoadOptions& opt) {
  Tokens t(path, s);
  TriangleMesh m;
  for (;;) {
    const std::string_view w = t.next();
    if (w.empty()) break;
    if (w != "solid") fail_line(path, t.line(), "expected 'solid', got '" + std::string(w) + "'");
    const std::string name = t.rest_of_line();
    const std::uint8_t label = label_for_group(name.substr(0, name.find_first_of(" \t")), opt);
    for (;;) {
      const std::string_view k = t.next();
      if (k == "endsolid") {
        t.rest_of_line();
        break;
      }
      if (k.empty()) fail_line(path, t.line(), "end of file before 'endsolid'");
      if (k != "facet")
        fail_line(path, t.line(), "expected 'facet' or 'endsolid', got '" + std::string(k) + "'");
      const std::size_t facet_line = t.line();
      t.expect("normal");
      Eigen::Vector3d normal;
      for (int i = 0; i < 3; ++i) normal[i] = t.number("facet normal");
      if (!finite(normal)) fail_line(path, facet_line, "facet normal is not finite (NaN/inf)");
      t.expect("outer");
      t.expect("loop");
      const auto base = static_cast<std::uint32_t>(m.vertices.size());
      int nv = 0;
      for (;;) {
        const std::string_view v = t.next();
        if (v == "endloop") break;
        if (v != "vertex")
          fail_line(path, t.line(),
                    "expected 'vertex' or 'endloop', got " +
                        (v.empty() ? std::string("end of file") : "'" + std::string(v) + "'"));
        Eigen::Vector3d p;
        for (int i = 0; i < 3; ++i) p[i] = t.number("vertex coordinate");
        if (!finite(p)) fail_line(path, t.line(), "vertex is not finite");
        if (nv < 3) m.vertices.push_back(p);
        ++nv;
      }
      if (nv != 3)
        fail_line(path, facet_line,
                  "facet has " + std::to_string(nv) + " vertices (" +
                      (nv < 3 ? "missing vertex" : "STL facets are triangles") + ")");
      t.expect("endfacet");
      m.faces.push_back({base, base + 1, base + 2});
      m.labels.push_back(label);
    }
  }
  check_result(path, m);
  return m;
}

// ---- PLY ------------------------------------------------------------------------------------

enum class PlyType { kI8, kU8, kI16, kU16, kI32, kU32, kF32, kF64 };

bool ply_type(const std::string& n, PlyType* t) {
  static const std::pair<const char*, PlyType> kTypes[] = {
      {"char", PlyType::kI8},    {"int8", PlyType::kI8},     {"uchar", PlyType::kU8},
      {"uint8", PlyType::kU8},   {"short", PlyType::kI16},   {"int16", PlyType::kI16},
      {"ushort", PlyType::kU16}, {"uint16", PlyType::kU16},  {"int", PlyType::kI32},
      {"int32", PlyType::kI32},  {"uint", PlyType::kU32},    {"uint32", PlyType::kU32},
      {"float", PlyType::kF32},  {"float32", PlyType::kF32}, {"double", PlyType::kF64},
      {"float64", PlyType::kF64}};
  for (const auto& [name, type] : kTypes)
    if (n == name) {
      *t = type;
      return true;
    }
  return false;
}
std::size_t ply_size(PlyType t) {
  switch (t) {
    case PlyType::kI8:
    case PlyType::kU8:
      return 1;
    case PlyType::kI16:
    case PlyType::kU16:
      return 2;
    case PlyType::kI32:
    case PlyType::kU32:
    case PlyType::kF32:
      return 4;
    case PlyType::kF64:
      return 8;
  }
  return 1;
}
bool ply_integral(PlyType t) { return t != PlyType::kF32 && t != PlyType::kF64; }

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::kF32;
  bool list = false;
  PlyType count_type = PlyType::kU8;
};
struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::vector<PlyProperty> props;
};

// Reads one scalar of a PLY body, ASCII or binary little-endian.
class PlyBody {
 public:
  PlyBody(const std::string& path, const std::string& s, std::size_t pos, std::size_t line,
          bool ascii)
      : path_(path), s_(s), ascii_(ascii), pos_(pos), tok_(path, s, pos, line) {}

  double read(PlyType t, const std::string& what) {
    if (ascii_) {
      const std::string_view v = tok_.next();
      if (v.empty())
        fail_line(path_, tok_.line(),
                  "file ends before " + what + " (header lies about the counts?)");
      return tok_.parse_double(v, what.c_str());
    }
    const std::size_t n = ply_size(t);
    if (pos_ + n > s_.size())
      fail_byte(path_, pos_, "file ends before " + what + " (header lies about the counts?)");
    const char* p = s_.data() + pos_;
    pos_ += n;
    switch (t) {
      case PlyType::kI8:
        return static_cast<std::int8_t>(*p);
      case PlyType::kU8:
        return static_cast<std::uint8_t>(*p);
      case PlyType::kI16: {
        std::int16_t v;
        std::memcpy(&v, p, 2);
        return v;
      }
      case PlyType::kU16: {
        std::uint16_t v;
        std::memcpy(&v, p, 2);
        return v;
      }
      case PlyType::kI32: {
        std::int32_t v;
        std::memcpy(&v, p, 4);
        return v;
      }
      case PlyType::kU32: {
        std::uint32_t v;
        std::memcpy(&v, p, 4);
        return v;
      }
      case PlyType::kF32: {
        float v;
        std::memcpy(&v, p, 4);
        return v;
      }
      case PlyType::kF64: {
        double v;
        std::memcpy(&v, p, 8);
        return v;
      }
    }
    return 0;
  }
  // "line N" or "byte N": where the record that starts now lies.
  [[noreturn]] void fail_here(const std::string& what, std::size_t record_pos,
                              std::size_t record_line) {
    if (ascii_) fail_line(path_, record_line, what);
    fail_byte(path_, record_pos, what);
  }
  std::size_t where_pos() const { return ascii_ ? 0 : pos_; }
  std::size_t where_line() { return ascii_ ? line_of_next() : 0; }
  // After the last element: nothing but whitespace (ASCII) or nothing (binary) may follow.
  void check_end() {
    if (ascii_) {
      const std::string_view t = tok_.next();
      if (!t.empty())
        fail_line(
            path_, tok_.line(),
            "data after the last element ('" + std::string(t) + "'): header lies about the counts");
    } else if (pos_ != s_.size()) {
      fail_byte(path_, pos_,
                std::to_string(s_.size() - pos_) +
                    " bytes after the last element: header lies about the counts");
    }
  }

 private:
  std::size_t line_of_next() {
    Tokens copy = tok_;
    copy.next();
    return copy.line();
  }
  const std::string& path_;
  const std::string& s_;
  bool ascii_;
  std::size_t pos_;
  Tokens tok_;
};

}  // namespace

std::uint8_t label_for_group(const std::string& raw, const MeshLoadOptions& opt) {
  const std::string name = lower(raw);
  for (const auto& [n, l] : opt.group_labels)
    if (lower(n) == name) return l;
  if (name.empty()) return opt.default_label;
  for (int l = 0; l < 256; ++l) {
    const char* pn = part_label_name(l);
    if (std::strcmp(pn, "?") == 0) break;
    if (name == pn) return static_cast<std::uint8_t>(l);
  }
  if (name == "ship") return kLabelShip;
  std::string digits = name;
  if (digits.rfind("label_", 0) == 0) digits = digits.substr(6);
  int v = -1;
  const auto r = std::from_chars(digits.data(), digits.data() + digits.size(), v);
  if (r.ec == std::errc() && r.ptr == digits.data() + digits.size() && v >= 0 && v <= 255)
    return static_cast<std::uint8_t>(v);
  return opt.default_label;
}

TriangleMesh load_stl(const std::string& path, const MeshLoadOptions& opt) {
  const std::string s = read_file(path);
  // Some binary files begin with "solid" too: a header count that matches the size wins.
  if (s.size() >= 84 && 84 + 50 * static_cast<std::uint64_t>(le32(s.data() + 80)) == s.size())
    return stl_binary(path, s, opt);
  std::size_t i = 0;
  while (i < s.size() && std::isspace(static_cast<unsigned char>(s[i]))) ++i;
  if (s.compare(i, 5, "solid") == 0 && s.find("facet", i) != std::string::npos)
    return stl_ascii(path, s, opt);
  if (s.compare(i, 5, "solid") == 0 && s.size() < 84) return stl_ascii(path, s, opt);
  return stl_binary(path, s, opt);
}

TriangleMesh load_obj(const std::string& path, const MeshLoadOptions& opt) {
  const std::string s = read_file(path);
  TriangleMesh m;
  std::uint8_t label = opt.default_label;
  std::istringstream in(s);
  std::string line;
  std::size_t ln = 0;
  std::vector<std::uint32_t> poly;
  while (std::getline(in, line)) {
    ++ln;
    if (const auto c = line.find('#'); c != std::string::npos) line.resize(c);
    Tokens t(path, line, 0, ln);
    const std::string_view key = t.next();
    if (key.empty()) continue;
    if (key == "v") {
      Eigen::Vector3d p;
      for (int i = 0; i < 3; ++i) {
        const std::string_view v = t.next();
        if (v.empty())
          fail_line(path, ln,
                    "vertex has " + std::to_string(i) +
                        " coordinates, needs 3 (missing vertex coordinate)");
        p[i] = t.parse_double(v, "vertex coordinate");
      }
      if (!finite(p)) fail_line(path, ln, "vertex is not finite (NaN/inf)");
      m.vertices.push_back(p);
    } else if (key == "f") {
      poly.clear();
      for (std::string_view r = t.next(); !r.empty(); r = t.next()) {
        const std::string_view idx = r.substr(0, r.find('/'));
        long long v = 0;
        const auto res = std::from_chars(idx.data(), idx.data() + idx.size(), v);
        if (res.ec != std::errc() || res.ptr != idx.data() + idx.size() || v == 0)
          fail_line(path, ln, "bad face vertex reference '" + std::string(r) + "'");
        const long long nv = static_cast<long long>(m.vertices.size());
        const long long i = v > 0 ? v - 1 : nv + v;
        if (i < 0 || i >= nv)
          fail_line(path, ln,
                    "face refers to vertex " + std::to_string(v) + ", but only " +
                        std::to_string(nv) + " vertices are defined so far (missing vertex)");
        poly.push_back(static_cast<std::uint32_t>(i));
      }
      if (poly.size() < 3)
        fail_line(path, ln,
                  "face has " + std::to_string(poly.size()) + " vertices, needs at least 3");
      for (std::size_t k = 1; k + 1 < poly.size(); ++k) {  // fan-triangulate polygons
        m.faces.push_back({poly[0], poly[k], poly[k + 1]});
        m.labels.push_back(label);
      }
    } else if (key == "g" || key == "o" || key == "usemtl") {
      const std::string_view name = t.next();
      label = label_for_group(std::string(name), opt);
    }
    // vt, vn, s, mtllib, l, p and the rest carry nothing the ray caster uses.
  }
  check_result(path, m);
  return m;
}

TriangleMesh load_ply(const std::string& path, const MeshLoadOptions& opt) {
  const std::string s = read_file(path);
  // Header: line by line up to end_header.
  std::size_t pos = 0, ln = 0;
  auto getline = [&](std::string* out) {
    if (pos >= s.size()) return false;
    std::size_t e = s.find('\n', pos);
    if (e == std::string::npos) e = s.size();
    *out = s.substr(pos, e - pos);
    if (!out->empty() && out->back() == '\r') out->pop_back();
    pos = std::min(e + 1, s.size());
    ++ln;
    return true;
  };
  std::string line;
  if (!getline(&line) || line != "ply")
    fail_line(path, 1, "not a PLY file (first line is not 'ply')");
  bool ascii = false, have_format = false, ended = false;
  std::vector<PlyElement> elems;
  while (getline(&line)) {
    std::istringstream ls(line);
    std::string w;
    ls >> w;
    if (w.empty() || w == "comment" || w == "obj_info") continue;
    if (w == "format") {
      std::string f;
      ls >> f;
      if (f == "ascii")
        ascii = true;
      else if (f == "binary_little_endian")
        ascii = false;
      else if (f == "binary_big_endian")
        fail_line(path, ln, "binary_big_endian PLY is not supported (convert to little endian)");
      else
        fail_line(path, ln, "unknown PLY format '" + f + "'");
      have_format = true;
    } else if (w == "element") {
      PlyElement e;
      long long n = -1;
      ls >> e.name >> n;
      if (e.name.empty() || n < 0) fail_line(path, ln, "bad element line '" + line + "'");
      e.count = static_cast<std::uint64_t>(n);
      elems.push_back(e);
    } else if (w == "property") {
      if (elems.empty()) fail_line(path, ln, "property before any element");
      PlyProperty p;
      std::string t1;
      ls >> t1;
      if (t1 == "list") {
        std::string ct, it;
        ls >> ct >> it >> p.name;
        p.list = true;
        if (!ply_type(ct, &p.count_type) || !ply_integral(p.count_type) || !ply_type(it, &p.type))
          fail_line(path, ln, "bad list property '" + line + "'");
      } else {
        ls >> p.name;
        if (!ply_type(t1, &p.type)) fail_line(path, ln, "unknown property type '" + t1 + "'");
      }
      if (p.name.empty()) fail_line(path, ln, "property without a name");
      elems.back().props.push_back(p);
    } else if (w == "end_header") {
      ended = true;
      break;
    } else {
      fail_line(path, ln, "unknown header line '" + line + "'");
    }
  }
  if (!ended) fail(path, "no end_header");
  if (!have_format) fail(path, "no format line in the header");

  TriangleMesh m;
  PlyBody body(path, s, pos, ln + 1, ascii);
  bool have_vertices = false, have_faces = false;
  for (const PlyElement& e : elems) {
    const bool is_vertex = e.name == "vertex", is_face = e.name == "face";
    int xyz[3] = {-1, -1, -1}, idx_prop = -1, label_prop = -1;
    for (std::size_t k = 0; k < e.props.size(); ++k) {
      const PlyProperty& p = e.props[k];
      if (is_vertex && !p.list) {
        if (p.name == "x") xyz[0] = static_cast<int>(k);
        if (p.name == "y") xyz[1] = static_cast<int>(k);
        if (p.name == "z") xyz[2] = static_cast<int>(k);
      }
      if (is_face && p.list && (p.name == "vertex_indices" || p.name == "vertex_index"))
        idx_prop = static_cast<int>(k);
      if (is_face && !p.list && p.name == "label") label_prop = static_cast<int>(k);
    }
    if (is_vertex) {
      if (xyz[0] < 0 || xyz[1] < 0 || xyz[2] < 0)
        fail(path, "element vertex lacks one of the properties x, y, z");
      have_vertices = true;
    }
    if (is_face) {
      if (idx_prop < 0) fail(path, "element face lacks a vertex_indices list");
      have_faces = true;
    }
    // An element without properties occupies no bytes: skipping it keeps a huge count from
    // spinning through records that read nothing.
    if (e.props.empty()) continue;
    for (std::uint64_t i = 0; i < e.count; ++i) {
      const std::size_t rec_pos = body.where_pos();
      const std::size_t rec_line = body.where_line();
      const std::string what = e.name + " " + std::to_string(i);
      Eigen::Vector3d v = Eigen::Vector3d::Zero();
      std::vector<std::uint32_t> poly;
      int label = opt.default_label;
      for (std::size_t k = 0; k < e.props.size(); ++k) {
        const PlyProperty& p = e.props[k];
        if (p.list) {
          const double n = body.read(p.count_type, what + " list count");
          // A count beyond the file's size cannot be honest (each entry takes a byte at least),
          // and one beyond long long's range would not even convert (found by tests/fuzz).
          if (!(n >= 0) || n != std::floor(n) || n > static_cast<double>(s.size()))
            body.fail_here(what + ": bad list count", rec_pos, rec_line);
          for (long long j = 0; j < static_cast<long long>(n); ++j) {
            const double x = body.read(p.type, what + " index " + std::to_string(j));
            if (static_cast<int>(k) == idx_prop) {
              if (!(x >= 0) || x != std::floor(x) || x >= 4294967295.0)
                body.fail_here(what + ": bad vertex index", rec_pos, rec_line);
              poly.push_back(static_cast<std::uint32_t>(x));
            }
          }
        } else {
          const double x = body.read(p.type, what + " property " + p.name);
          if (is_vertex)
            for (int c = 0; c < 3; ++c)
              if (static_cast<int>(k) == xyz[c]) v[c] = x;
          if (static_cast<int>(k) == label_prop) {
            if (!(x >= 0 && x <= 255) || x != std::floor(x))
              body.fail_here(what + ": label " + std::to_string(x) + " is not in 0..255", rec_pos,
                             rec_line);
            label = static_cast<int>(x);
          }
        }
      }
      if (is_vertex) {
        if (!finite(v)) body.fail_here(what + " is not finite (NaN/inf)", rec_pos, rec_line);
        m.vertices.push_back(v);
      }
      if (is_face) {
        if (poly.size() < 3)
          body.fail_here(
              what + " has " + std::to_string(poly.size()) + " vertices, needs at least 3", rec_pos,
              rec_line);
        for (const std::uint32_t q : poly)
          if (q >= m.vertices.size())
            body.fail_here(what + " refers to vertex " + std::to_string(q) + ", but there are " +
                               std::to_string(m.vertices.size()) + " (missing vertex)",
                           rec_pos, rec_line);
        for (std::size_t k = 1; k + 1 < poly.size(); ++k) {
          m.faces.push_back({poly[0], poly[k], poly[k + 1]});
          m.labels.push_back(static_cast<std::uint8_t>(label));
        }
      }
    }
  }
  body.check_end();
  if (!have_vertices) fail(path, "no vertex element");
  if (!have_faces) fail(path, "no face element");
  check_result(path, m);
  return m;
}

TriangleMesh load_mesh(const std::string& path, const MeshLoadOptions& opt) {
  const auto dot = path.find_last_of('.');
  const std::string ext = dot == std::string::npos ? "" : lower(path.substr(dot + 1));
  if (ext == "stl") return load_stl(path, opt);
  if (ext == "obj") return load_obj(path, opt);
  if (ext == "ply") return load_ply(path, opt);
  fail(path, "unknown mesh format '." + ext + "' (expected .stl, .obj or .ply)");
}

}  // namespace echosight

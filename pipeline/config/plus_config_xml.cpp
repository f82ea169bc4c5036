#include "pipeline/config/plus_config_xml.h"

#include <Eigen/LU>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace echosight {

namespace {

[[noreturn]] void fail(const std::string& source, int line, const std::string& what) {
  std::string msg = source;
  if (line > 0) msg += ": line " + std::to_string(line);
  throw std::runtime_error(msg + ": " + what);
}

bool is_name_char(char c) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' ||
         c == ':' || c == '.' || c == '-' || static_cast<unsigned char>(c) >= 0x80;
}
bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; }

void append_utf8(std::string* out, unsigned long cp) {
  if (cp < 0x80) {
    out->push_back(static_cast<char>(cp));
  } else if (cp < 0x800) {
    out->push_back(static_cast<char>(0xC0 | (cp >> 6)));
    out->push_back(static_cast<char>(0x80 | (cp & 0x3F)));
  } else if (cp < 0x10000) {
    out->push_back(static_cast<char>(0xE0 | (cp >> 12)));
    out->push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F)));
    out->push_back(static_cast<char>(0x80 | (cp & 0x3F)));
  } else {
    out->push_back(static_cast<char>(0xF0 | (cp >> 18)));
    out->push_back(static_cast<char>(0x80 | ((cp >> 12) & 0x3F)));
    out->push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F)));
    out->push_back(static_cast<char>(0x80 | (cp & 0x3F)));
  }
}

// The XML scanner: one pass over the text, tracking line numbers for the messages.
class Scanner {
 public:
  Scanner(std::string_view text, const std::string& source) : s_(text), source_(source) {}

  std::vector<PlusConfigXml::Element> run() {
    std::vector<PlusConfigXml::Element> elements;
    std::vector<std::pair<std::string, int>> open;  // name, line
    while (i_ < s_.size()) {
      if (s_[i_] != '<') {
        advance(1);
        continue;
      }
      if (starts("<!--")) {
        skip_past("-->", "comment");
      } else if (starts("<![CDATA[")) {
        skip_past("]]>", "CDATA section");
      } else if (starts("<?")) {
        skip_past("?>", "processing instruction");
      } else if (starts("<!")) {
        skip_doctype();
      } else if (starts("</")) {
        const int line = line_;
        advance(2);
        const std::string name = read_name("closing tag");
        skip_space();
        expect('>', "closing tag </" + name);
        if (open.empty()) fail(source_, line, "closing tag </" + name + "> without an opening tag");
        if (open.back().first != name)
          fail(source_, line,
               "closing tag </" + name + "> does not match <" + open.back().first +
                   "> opened at line " + std::to_string(open.back().second));
        open.pop_back();
      } else {
        PlusConfigXml::Element e;
        e.line = line_;
        e.parent = open.empty() ? "" : open.back().first;
        advance(1);
        e.name = read_name("tag");
        const bool self_closing = read_attributes(&e);
        if (!self_closing) open.emplace_back(e.name, e.line);
        elements.push_back(std::move(e));
      }
    }
    if (!open.empty())
      fail(source_, open.back().second,
           "<" + open.back().first + "> is never closed (file truncated?)");
    if (elements.empty()) fail(source_, 0, "no XML elements (empty or not an XML file)");
    return elements;
  }

 private:
  bool starts(std::string_view p) const { return s_.substr(i_, p.size()) == p; }
  void advance(std::size_t n) {
    for (std::size_t k = 0; k < n && i_ < s_.size(); ++k, ++i_)
      if (s_[i_] == '\n') ++line_;
  }
  void skip_space() {
    while (i_ < s_.size() && is_space(s_[i_])) advance(1);
  }
  void skip_past(std::string_view end, const char* what) {
    const int line = line_;
    const auto e = s_.find(end, i_);
    if (e == std::string_view::npos) fail(source_, line, std::string("unterminated ") + what);
    advance(e + end.size() - i_);
  }
  void skip_doctype() {
    // <!DOCTYPE x [ ... ]>: an internal subset may contain '>' characters.
    const int line = line_;
    int depth = 0;
    while (i_ < s_.size()) {
      const char c = s_[i_];
      advance(1);
      if (c == '[') ++depth;
      if (c == ']') --depth;
      if (c == '>' && depth <= 0) return;
    }
    fail(source_, line, "unterminated <!...> declaration");
  }
  void expect(char c, const std::string& where) {
    if (i_ >= s_.size()) fail(source_, line_, "file ends inside " + where);
    if (s_[i_] != c)
      fail(source_, line_,
           std::string("expected '") + c + "' in " + where + ", got '" + s_[i_] + "'");
    advance(1);
  }
  std::string read_name(const char* what) {
    const std::size_t b = i_;
    while (i_ < s_.size() && is_name_char(s_[i_])) advance(1);
    if (i_ == b) fail(source_, line_, std::string("expected a name in ") + what);
    return std::string(s_.substr(b, i_ - b));
  }
  // Reads attributes up to '>' or '/>'; returns true for '/>'.
  bool read_attributes(PlusConfigXml::Element* e) {
    const std::string where = "<" + e->name + "> (line " + std::to_string(e->line) + ")";
    for (;;) {
      skip_space();
      if (i_ >= s_.size()) fail(source_, e->line, "file ends inside " + where);
      if (s_[i_] == '>') {
        advance(1);
        return false;
      }
      if (starts("/>")) {
        advance(2);
        return true;
      }
      const std::string key = read_name(where.c_str());
      skip_space();
      expect('=', "attribute " + key + " of " + where);
      skip_space();
      if (i_ >= s_.size() || (s_[i_] != '"' && s_[i_] != '\''))
        fail(source_, line_, "attribute " + key + " of " + where + ": value must be quoted");
      const char q = s_[i_];
      const int vline = line_;
      advance(1);
      const auto end = s_.find(q, i_);
      if (end == std::string_view::npos)
        fail(source_, vline, "attribute " + key + " of " + where + ": unterminated quote");
      std::string value = decode(s_.substr(i_, end - i_), vline);
      advance(end + 1 - i_);
      if (e->attribute(key))
        fail(source_, vline, "attribute " + key + " of " + where + " given twice");
      e->attributes.emplace_back(key, std::move(value));
    }
  }
  std::string decode(std::string_view v, int line) const {
    std::string out;
    out.reserve(v.size());
    for (std::size_t k = 0; k < v.size(); ++k) {
      if (v[k] != '&') {
        out.push_back(v[k]);
        continue;
      }
      const auto semi = v.find(';', k);
      if (semi == std::string_view::npos) fail(source_, line, "'&' without ';' in a value");
      const std::string_view ent = v.substr(k + 1, semi - k - 1);
      if (ent == "amp")
        out += '&';
      else if (ent == "lt")
        out += '<';
      else if (ent == "gt")
        out += '>';
      else if (ent == "quot")
        out += '"';
      else if (ent == "apos")
        out += '\'';
      else if (ent.size() > 1 && ent[0] == '#') {
        const bool hex = ent[1] == 'x' || ent[1] == 'X';
        const std::string_view digits = ent.substr(hex ? 2 : 1);
        unsigned long cp = 0;
        const auto r =
            std::from_chars(digits.data(), digits.data() + digits.size(), cp, hex ? 16 : 10);
        if (digits.empty() || r.ec != std::errc() || r.ptr != digits.data() + digits.size() ||
            cp == 0 || cp > 0x10FFFF)
          fail(source_, line, "bad character reference &" + std::string(ent) + ";");
        append_utf8(&out, cp);
      } else {
        fail(source_, line, "unknown entity &" + std::string(ent) + ";");
      }
      k = semi;
    }
    return out;
  }

  std::string_view s_;
  const std::string& source_;
  std::size_t i_ = 0;
  int line_ = 1;
};

// Whitespace-separated finite numbers; false on anything else.
bool parse_numbers(const std::string& text, std::vector<double>* out) {
  out->clear();
  std::size_t i = 0;
  while (i < text.size()) {
    while (i < text.size() && is_space(text[i])) ++i;
    std::size_t j = i;
    while (j < text.size() && !is_space(text[j])) ++j;
    if (j > i) {
      const char* b = text.data() + i;
      if (*b == '+') ++b;
      double v = 0;
      const auto r = std::from_chars(b, text.data() + j, v);
      if (r.ec != std::errc() || r.ptr != text.data() + j || !std::isfinite(v)) return false;
      out->push_back(v);
    }
    i = j;
  }
  return true;
}

template <std::size_t N>
std::array<double, N> numbers_attr(const std::string& source, const PlusConfigXml::Element& e,
                                   const char* key, const std::string& value) {
  std::vector<double> v;
  if (!parse_numbers(value, &v))
    fail(source, e.line, "<" + e.name + "> " + key + "=\"" + value + "\": not numbers");
  if (v.size() != N)
    fail(source, e.line,
         "<" + e.name + "> " + key + "=\"" + value + "\": " + std::to_string(v.size()) +
             " numbers, expected " + std::to_string(N));
  std::array<double, N> a{};
  for (std::size_t k = 0; k < N; ++k) a[k] = v[k];
  return a;
}

template <std::size_t N>
std::array<int, N> ints_attr(const std::string& source, const PlusConfigXml::Element& e,
                             const char* key, const std::string& value) {
  const std::array<double, N> d = numbers_attr<N>(source, e, key, value);
  std::array<int, N> a{};
  for (std::size_t k = 0; k < N; ++k) {
    if (d[k] != std::floor(d[k]) || std::fabs(d[k]) > 1e6)
      fail(source, e.line, "<" + e.name + "> " + key + "=\"" + value + "\": not whole pixels");
    a[k] = static_cast<int>(d[k]);
  }
  return a;
}

}  // namespace

const std::string* PlusConfigXml::Element::attribute(std::string_view key) const {
  for (const auto& [k, v] : attributes)
    if (k == key) return &v;
  return nullptr;
}

PlusConfigXml PlusConfigXml::load(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, 0, std::string("cannot open PLUS configuration: ") + std::strerror(errno));
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) fail(path, 0, "read error");
  return parse(ss.str(), path);
}

PlusConfigXml PlusConfigXml::parse(std::string_view xml, const std::string& source) {
  PlusConfigXml c;
  c.source_ = source;
  c.elements_ = Scanner(xml, source).run();
  for (const Element& e : c.elements_) {
    if (e.name == "Transform" && e.parent == "CoordinateDefinitions") {
      PlusTransform t;
      t.line = e.line;
      const std::string* from = e.attribute("From");
      const std::string* to = e.attribute("To");
      const std::string* m = e.attribute("Matrix");
      if (!from || !to || from->empty() || to->empty())
        fail(source, e.line, "<Transform> needs From and To attributes");
      if (!m)
        fail(source, e.line, "<Transform From=\"" + *from + "\" To=\"" + *to + "\"> has no Matrix");
      t.from = *from;
      t.to = *to;
      const auto v = numbers_attr<16>(source, e, "Matrix", *m);
      for (int r = 0; r < 4; ++r)
        for (int k = 0; k < 4; ++k) t.matrix(r, k) = v[r * 4 + k];
      for (const PlusTransform& other : c.transforms_)
        if (other.from == t.from && other.to == t.to)
          fail(source, e.line,
               "transform " + t.from + " -> " + t.to + " defined twice (first at line " +
                   std::to_string(other.line) + ")");
      c.transforms_.push_back(std::move(t));
    } else if (e.name == "VolumeReconstruction" && !c.volume_.present) {
      PlusVolumeReconstruction& v = c.volume_;
      v.present = true;
      v.line = e.line;
      for (const auto& [key, value] : e.attributes) {
        if (key == "ClipRectangleOrigin")
          v.clip_origin_px = ints_attr<2>(source, e, "ClipRectangleOrigin", value);
        else if (key == "ClipRectangleSize")
          v.clip_size_px = ints_attr<2>(source, e, "ClipRectangleSize", value);
        else if (key == "OutputSpacing")
          v.output_spacing_mm = numbers_attr<3>(source, e, "OutputSpacing", value);
        else if (key == "FanOriginPixel" || key == "FanOrigin")
          v.fan_origin_px = numbers_attr<2>(source, e, key.c_str(), value);
        else if (key == "FanAnglesDeg" || key == "FanAngles")
          v.fan_angles_deg = numbers_attr<2>(source, e, key.c_str(), value);
        else if (key == "FanRadiusStartPixel")
          v.fan_radius_start_px = numbers_attr<1>(source, e, key.c_str(), value)[0];
        else if (key == "FanRadiusStopPixel")
          v.fan_radius_stop_px = numbers_attr<1>(source, e, key.c_str(), value)[0];
      }
    }
  }
  return c;
}

std::optional<Eigen::Matrix4d> PlusConfigXml::find_transform(std::string_view from,
                                                             std::string_view to) const {
  for (const PlusTransform& t : transforms_)
    if (t.from == from && t.to == to) return t.matrix;
  for (const PlusTransform& t : transforms_) {
    if (t.from == to && t.to == from) {
      // PLUS's transform repository answers the reverse direction by inversion as well.
      Eigen::Matrix4d inv;
      bool invertible = false;
      t.matrix.computeInverseWithCheck(inv, invertible);
      if (invertible) return inv;
    }
  }
  return std::nullopt;
}

Eigen::Matrix4d PlusConfigXml::transform(std::string_view from, std::string_view to) const {
  if (auto m = find_transform(from, to)) return *m;
  std::string defined;
  for (const PlusTransform& t : transforms_)
    defined += (defined.empty() ? "" : ", ") + t.from + " -> " + t.to;
  fail(source_, 0,
       "no transform " + std::string(from) + " -> " + std::string(to) +
           " in <CoordinateDefinitions> (defined: " + (defined.empty() ? "none" : defined) + ")");
}

const PlusConfigXml::Element* PlusConfigXml::find_element(std::string_view name) const {
  for (const Element& e : elements_)
    if (e.name == name) return &e;
  return nullptr;
}

}  // namespace echosight

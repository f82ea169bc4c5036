#include "inference/weights_file.h"

#include <zlib.h>

#include <cstring>
#include <fstream>
#include <iterator>

namespace echosight::seg {

namespace {
void put(std::string& s, const void* p, std::size_t n) { s.append(static_cast<const char*>(p), n); }
template <typename T>
void put_v(std::string& s, T v) {
  put(s, &v, sizeof v);
}

// Bounds-checked little-endian reader over the file's bytes.
struct Reader {
  const std::string& b;
  std::size_t at = 0;
  bool ok = true;
  template <typename T>
  T get() {
    T v{};
    if (at + sizeof(T) > b.size()) {
      ok = false;
      return v;
    }
    std::memcpy(&v, b.data() + at, sizeof(T));
    at += sizeof(T);
    return v;
  }
  std::string str(std::size_t n) {
    if (at + n > b.size()) {
      ok = false;
      return {};
    }
    std::string s = b.substr(at, n);
    at += n;
    return s;
  }
};
constexpr std::uint32_t kMaxTensors = 4096;
constexpr std::uint32_t kMaxRank = 8;
}  // namespace

const WeightTensor* WeightFile::find(const std::string& name) const noexcept {
  for (const auto& t : tensors)
    if (t.name == name) return &t;
  return nullptr;
}

std::string shape_string(const std::vector<std::int64_t>& shape) {
  std::string s = "[";
  for (std::size_t i = 0; i < shape.size(); ++i) s += (i ? "," : "") + std::to_string(shape[i]);
  return s + "]";
}

std::string write_weight_file(const std::string& path, const WeightFile& w) {
  std::string s;
  put(s, kWeightsMagic, 8);
  put_v(s, kWeightsVersion);
  put_v(s, static_cast<std::uint32_t>(w.architecture.size()));
  put(s, w.architecture.data(), w.architecture.size());
  put_v(s, static_cast<std::uint32_t>(w.tensors.size()));
  for (const auto& t : w.tensors) {
    std::int64_t n = 1;
    for (auto d : t.shape) n *= d;
    if (n != static_cast<std::int64_t>(t.data.size()))
      return path + ": tensor '" + t.name + "' has " + std::to_string(t.data.size()) +
             " values for shape " + shape_string(t.shape);
    put_v(s, static_cast<std::uint32_t>(t.name.size()));
    put(s, t.name.data(), t.name.size());
    put_v(s, static_cast<std::uint32_t>(t.shape.size()));
    for (auto d : t.shape) put_v(s, d);
  }
  for (const auto& t : w.tensors) put(s, t.data.data(), 4 * t.data.size());
  put_v(s, static_cast<std::uint32_t>(crc32(crc32(0, nullptr, 0),
                                            reinterpret_cast<const Bytef*>(s.data()),
                                            static_cast<uInt>(s.size()))));
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return path + ": cannot create";
  out.write(s.data(), static_cast<std::streamsize>(s.size()));
  return out ? "" : path + ": write failed";
}

WeightLoad read_weight_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return {{}, path + ": cannot open weight file"};
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return parse_weight_file(bytes, path);
}

WeightLoad parse_weight_file(const std::string& b, const std::string& what) {
  WeightLoad r;
  const auto fail = [&](const std::string& msg) {
    r.file = {};
    r.error = what + ": " + msg;
    return r;
  };
  if (b.size() < 12) return fail("truncated (" + std::to_string(b.size()) + " bytes, no header)");
  if (std::memcmp(b.data(), kWeightsMagic, 8) != 0)
    return fail("not an echosight weight file (bad magic)");
  Reader rd{b, 8};
  const auto version = rd.get<std::uint32_t>();
  if (version != kWeightsVersion)
    return fail("weight file version " + std::to_string(version) + ", this build reads version " +
                std::to_string(kWeightsVersion));
  const auto arch_len = rd.get<std::uint32_t>();
  r.file.architecture = rd.str(arch_len);
  const auto count = rd.get<std::uint32_t>();
  if (!rd.ok) return fail("truncated in the header");
  if (count > kMaxTensors) return fail("implausible tensor count " + std::to_string(count));
  std::uint64_t values = 0;
  r.file.tensors.resize(count);
  for (auto& t : r.file.tensors) {
    t.name = rd.str(rd.get<std::uint32_t>());
    const auto rank = rd.get<std::uint32_t>();
    if (!rd.ok) return fail("truncated in the tensor table");
    if (rank > kMaxRank) return fail("tensor '" + t.name + "' has rank " + std::to_string(rank));
    std::uint64_t n = 1;
    for (std::uint32_t i = 0; i < rank; ++i) {
      const auto d = rd.get<std::int64_t>();
      if (d < 0 || d > (std::int64_t{1} << 32))
        return fail("tensor '" + t.name + "' has dimension " + std::to_string(d));
      t.shape.push_back(d);
      n *= static_cast<std::uint64_t>(d);
    }
    if (!rd.ok) return fail("truncated in the tensor table");
    values += n;
    if (values > b.size()) return fail("truncated: tensor data larger than the file");
  }
  const std::uint64_t expect = rd.at + 4 * values + 4;
  if (expect > b.size())
    return fail("truncated: header declares " + std::to_string(expect) + " bytes, file has " +
                std::to_string(b.size()));
  if (expect < b.size())
    return fail("trailing bytes: header declares " + std::to_string(expect) + " bytes, file has " +
                std::to_string(b.size()));
  std::uint32_t stored;
  std::memcpy(&stored, b.data() + b.size() - 4, 4);
  const auto crc = static_cast<std::uint32_t>(crc32(crc32(0, nullptr, 0),
                                                    reinterpret_cast<const Bytef*>(b.data()),
                                                    static_cast<uInt>(b.size() - 4)));
  if (crc != stored) return fail("checksum mismatch (corrupt file)");
  for (auto& t : r.file.tensors) {
    std::size_t n = 1;
    for (auto d : t.shape) n *= static_cast<std::size_t>(d);
    t.data.resize(n);
    std::memcpy(t.data.data(), b.data() + rd.at, 4 * n);
    rd.at += 4 * n;
  }
  return r;
}

const WeightTensor* expect_tensor(const WeightFile& w, const std::string& name,
                                  const std::vector<std::int64_t>& shape, std::string* error) {
  const WeightTensor* t = w.find(name);
  if (!t) {
    *error = "missing tensor '" + name + "' (architecture '" + w.architecture + "')";
    return nullptr;
  }
  if (t->shape != shape) {
    *error = "tensor '" + name + "' has shape " + shape_string(t->shape) +
             ", the architecture expects " + shape_string(shape);
    return nullptr;
  }
  return t;
}

}  // namespace echosight::seg

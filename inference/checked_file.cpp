#include "inference/checked_file.h"

#include <zlib.h>

#include <fstream>
#include <iterator>

namespace echosight {

CrcFileWriter::~CrcFileWriter() {
  if (f_) std::fclose(f_);
}

std::string CrcFileWriter::open(const std::string& path, const char magic[8],
                                std::uint32_t version) {
  path_ = path;
  failed_ = false;
  f_ = std::fopen(path.c_str(), "wb");
  if (!f_) return path + ": cannot create";
  crc_ = crc32(0, nullptr, 0);
  put(magic, 8);
  put_value(version);
  return status();
}

void CrcFileWriter::put(const void* p, std::size_t n) {
  if (n == 0 || !f_) return;
  if (std::fwrite(p, 1, n, f_) != n) failed_ = true;
  crc_ = crc32(crc_, static_cast<const Bytef*>(p), static_cast<uInt>(n));
}

std::string CrcFileWriter::status() const { return failed_ ? path_ + ": write failed" : ""; }

std::string CrcFileWriter::finish() {
  if (!f_) return path_ + ": not open";
  const auto crc = static_cast<std::uint32_t>(crc_);
  if (std::fwrite(&crc, 1, 4, f_) != 4) failed_ = true;
  if (std::fclose(f_) != 0) failed_ = true;
  f_ = nullptr;
  return status();
}

std::string read_file_bytes(const std::string& path, std::vector<unsigned char>* bytes) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return path + ": cannot open";
  bytes->assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  return "";
}

std::string check_magic_and_version(const std::vector<unsigned char>& b, const std::string& path,
                                    const char magic[8], std::uint32_t version,
                                    std::size_t header_bytes, const char* kind) {
  if (b.size() < header_bytes + 4)
    return path + ": truncated (" + std::to_string(b.size()) + " bytes, no full header)";
  if (std::memcmp(b.data(), magic, 8) != 0)
    return path + ": not an echosight " + kind + " (bad magic)";
  const auto v = load_le<std::uint32_t>(&b[8]);
  if (v != version)
    return path + ": " + kind + " version " + std::to_string(v) + ", this build reads " +
           std::to_string(version);
  return "";
}

bool crc_matches(const std::vector<unsigned char>& b) {
  if (b.size() < 4) return false;
  const auto crc = static_cast<std::uint32_t>(
      crc32(crc32(0, nullptr, 0), b.data(), static_cast<uInt>(b.size() - 4)));
  return crc == load_le<std::uint32_t>(&b[b.size() - 4]);
}

}  // namespace echosight

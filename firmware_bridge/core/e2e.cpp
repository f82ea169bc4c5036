#include "firmware_bridge/core/e2e.h"

namespace echosight::can {

std::uint8_t crc8_sae_j1850(const std::uint8_t* data, int n, std::uint8_t crc) noexcept {
  // Bitwise: 8 shifts per byte is fast enough for a few thousand frames per second on an MCU,
  // and needs no 256-byte table in flash.
  for (int i = 0; i < n; ++i) {
    crc ^= data[i];
    for (int b = 0; b < 8; ++b)
      crc = static_cast<std::uint8_t>((crc & 0x80) ? (crc << 1) ^ 0x1D : (crc << 1));
  }
  return crc;
}

std::uint8_t e2e_crc(std::uint16_t data_id, const std::uint8_t* data, int len) noexcept {
  const std::uint8_t id[2] = {static_cast<std::uint8_t>(data_id & 0xFF),
                              static_cast<std::uint8_t>(data_id >> 8)};
  std::uint8_t crc = crc8_sae_j1850(id, 2, 0xFF);
  if (len > 1) crc = crc8_sae_j1850(data + 1, len - 1, crc);
  return static_cast<std::uint8_t>(crc ^ 0xFF);
}

void e2e_protect(std::uint16_t data_id, std::uint8_t counter, std::uint8_t* data,
                 int len) noexcept {
  data[1] = static_cast<std::uint8_t>((data[1] & 0xF0) | (counter % kE2eCounterModulo));
  data[0] = e2e_crc(data_id, data, len);
}

E2eStatus E2eChecker::check(std::uint16_t data_id, const std::uint8_t* data, int len,
                            int* lost) noexcept {
  *lost = 0;
  if (len < 2) return E2eStatus::kBadCrc;
  if (data[0] != e2e_crc(data_id, data, len)) return E2eStatus::kBadCrc;
  const std::uint8_t c = e2e_counter(data);
  if (c >= kE2eCounterModulo) return E2eStatus::kBadCounter;
  if (!have_last) {
    have_last = true;
    last = c;
    return E2eStatus::kOk;
  }
  const int delta = (c + kE2eCounterModulo - last) % kE2eCounterModulo;
  if (delta == 0) return E2eStatus::kRepeated;  // last unchanged: the next one still fits
  last = c;
  if (delta == 1) return E2eStatus::kOk;
  *lost = delta - 1;
  return E2eStatus::kWrongSequence;
}

}  // namespace echosight::can

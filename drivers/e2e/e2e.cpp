#include "drivers/e2e/e2e.hpp"

#include <array>

namespace tcss::drivers {
namespace {

constexpr std::array<std::uint16_t, 256> make_crc16_table() {
  std::array<std::uint16_t, 256> t{};
  for (unsigned i = 0; i < 256; ++i) {
    std::uint16_t c = static_cast<std::uint16_t>(i << 8);
    for (int b = 0; b < 8; ++b) {
      c = static_cast<std::uint16_t>((c & 0x8000) ? (c << 1) ^ 0x1021 : (c << 1));
    }
    t[i] = c;
  }
  return t;
}

constexpr std::array<std::uint8_t, 256> make_crc8_table() {
  std::array<std::uint8_t, 256> t{};
  for (unsigned i = 0; i < 256; ++i) {
    std::uint8_t c = static_cast<std::uint8_t>(i);
    for (int b = 0; b < 8; ++b) {
      c = static_cast<std::uint8_t>((c & 0x80) ? (c << 1) ^ 0x1D : (c << 1));
    }
    t[i] = c;
  }
  return t;
}

constexpr auto kCrc16Table = make_crc16_table();

/// Slicing by two: kCrc16Table2[i] is the CRC register after the byte i and one zero byte,
/// so two bytes take one step of two independent look-ups (the same CRC).
constexpr std::array<std::uint16_t, 256> make_crc16_table2() {
  std::array<std::uint16_t, 256> t{};
  for (unsigned i = 0; i < 256; ++i) {
    const std::uint16_t c = kCrc16Table[i];
    t[i] = static_cast<std::uint16_t>((c << 8) ^ kCrc16Table[c >> 8]);
  }
  return t;
}
constexpr auto kCrc16Table2 = make_crc16_table2();
constexpr auto kCrc8Table = make_crc8_table();

}  // namespace

std::uint16_t crc16_ccitt(const std::uint8_t* data, std::size_t n, std::uint16_t crc) noexcept {
  std::size_t i = 0;
  for (; i + 2 <= n; i += 2) {
    // The register xor the two bytes, then each byte's contribution from its own table.
    const unsigned hi = ((crc >> 8) ^ data[i]) & 0xFF;
    const unsigned lo = (crc ^ data[i + 1]) & 0xFF;
    crc = static_cast<std::uint16_t>(kCrc16Table2[hi] ^ kCrc16Table[lo]);
  }
  for (; i < n; ++i) {
    crc = static_cast<std::uint16_t>((crc << 8) ^ kCrc16Table[((crc >> 8) ^ data[i]) & 0xFF]);
  }
  return crc;
}

std::uint8_t crc8_j1850_update(const std::uint8_t* data, std::size_t n, std::uint8_t crc) noexcept {
  for (std::size_t i = 0; i < n; ++i)
    crc = kCrc8Table[crc ^ data[i]];
  return crc;
}

std::uint16_t e2e_fd_crc(std::uint16_t data_id, const std::uint8_t* payload,
                         std::size_t len) noexcept {
  const std::uint8_t id[2] = {static_cast<std::uint8_t>(data_id & 0xFF),
                              static_cast<std::uint8_t>(data_id >> 8)};
  std::uint16_t crc = crc16_ccitt(id, 2);
  if (len > 2) crc = crc16_ccitt(payload + 2, len - 2, crc);
  return crc;
}

std::uint8_t e2e_classic_crc(std::uint16_t data_id, const std::uint8_t* payload,
                             std::size_t len) noexcept {
  const std::uint8_t id[2] = {static_cast<std::uint8_t>(data_id & 0xFF),
                              static_cast<std::uint8_t>(data_id >> 8)};
  std::uint8_t crc = crc8_j1850_update(id, 2);
  if (len > 1) crc = crc8_j1850_update(payload + 1, len - 1, crc);
  return static_cast<std::uint8_t>(crc ^ 0xFF);
}

}  // namespace tcss::drivers

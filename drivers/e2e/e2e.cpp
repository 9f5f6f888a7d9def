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

/// Slicing by eight: kCrc16Slices[k][i] is the CRC register after the byte i followed by k zero
/// bytes (kCrc16Slices[0] is the byte-wise table). Eight bytes then take one step of eight
/// independent look-ups instead of a chain of eight dependent ones (the same CRC).
using Crc16Slices = std::array<std::array<std::uint16_t, 256>, 8>;
constexpr Crc16Slices make_crc16_slices() {
  Crc16Slices t{};
  t[0] = kCrc16Table;
  for (std::size_t k = 1; k < t.size(); ++k) {
    for (unsigned i = 0; i < 256; ++i) {
      const std::uint16_t c = t[k - 1][i];
      t[k][i] = static_cast<std::uint16_t>((c << 8) ^ kCrc16Table[c >> 8]);
    }
  }
  return t;
}
constexpr auto kCrc16Slices = make_crc16_slices();
constexpr auto kCrc8Table = make_crc8_table();

}  // namespace

std::uint16_t crc16_ccitt(const std::uint8_t* data, std::size_t n, std::uint16_t crc) noexcept {
  const auto& t = kCrc16Slices;
  std::size_t i = 0;
  for (; i + 8 <= n; i += 8) {
    // The register enters with the first two bytes; byte j's contribution is its table after
    // the 7 - j bytes that follow it.
    const unsigned b0 = ((crc >> 8) ^ data[i]) & 0xFF;
    const unsigned b1 = (crc ^ data[i + 1]) & 0xFF;
    crc = static_cast<std::uint16_t>(t[7][b0] ^ t[6][b1] ^ t[5][data[i + 2]] ^ t[4][data[i + 3]] ^
                                     t[3][data[i + 4]] ^ t[2][data[i + 5]] ^ t[1][data[i + 6]] ^
                                     t[0][data[i + 7]]);
  }
  for (; i < n; ++i) {
    crc = static_cast<std::uint16_t>((crc << 8) ^ t[0][((crc >> 8) ^ data[i]) & 0xFF]);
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

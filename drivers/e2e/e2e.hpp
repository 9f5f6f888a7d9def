// End-to-end protection of tcss frames, in the style of AUTOSAR E2E profiles: a CRC over a
// per-frame-family data ID and the payload, and a sequence counter checked by the receiver.
// Pure functions and a small checker state; docs/can-frames.md has the byte layouts.
//
//   FD frames (controller and axes buses): profile "P5-like": CRC-16/CCITT-FALSE
//     (poly 0x1021, init 0xFFFF, no reflection, no final xor) over the two data-ID bytes
//     (little endian) followed by payload bytes 2..len-1; CRC little endian in bytes 0..1;
//     8-bit counter in byte 2.
//   Classical frames (sensor bus): profile "P1-like": CRC-8/SAE-J1850 (poly 0x1D, init 0xFF,
//     final xor 0xFF) over the data-ID bytes followed by payload bytes 1..len-1; CRC in byte 0;
//     4-bit counter in the low nibble of byte 1.
#pragma once

#include <cstddef>
#include <cstdint>

namespace tcss::drivers {

/// @rt_safe CRC-16/CCITT-FALSE, continuing from `crc` (start with 0xFFFF).
[[nodiscard]] std::uint16_t crc16_ccitt(const std::uint8_t* data, std::size_t n,
                                        std::uint16_t crc = 0xFFFF) noexcept;
/// @rt_safe CRC-8/SAE-J1850 without the final xor, continuing from `crc` (start with 0xFF).
[[nodiscard]] std::uint8_t crc8_j1850_update(const std::uint8_t* data, std::size_t n,
                                             std::uint8_t crc = 0xFF) noexcept;

/// @rt_safe The FD-profile CRC of a payload (bytes 2..len-1) under data ID `data_id`.
[[nodiscard]] std::uint16_t e2e_fd_crc(std::uint16_t data_id, const std::uint8_t* payload,
                                       std::size_t len) noexcept;
/// @rt_safe The classical-profile CRC of a payload (bytes 1..len-1) under data ID `data_id`.
[[nodiscard]] std::uint8_t e2e_classic_crc(std::uint16_t data_id, const std::uint8_t* payload,
                                           std::size_t len) noexcept;

/// Outcome of checking one received frame's counter.
enum class E2eStatus : std::uint8_t {
  kFirst,     ///< first frame seen: accepted, no history to compare
  kOk,        ///< counter advanced by exactly one
  kLost,      ///< counter advanced by more than one: frames were lost; this one is accepted
  kRepeated,  ///< same counter as the previous frame: duplicate, dropped
};

/// Receiver-side counter check for one frame family (one CAN ID).
class E2eCounterCheck {
 public:
  /// `modulus`: 256 for 8-bit counters, 16 for 4-bit ones.
  E2eCounterCheck() noexcept = default;
  explicit E2eCounterCheck(std::uint16_t modulus) noexcept : modulus_(modulus) {}

  /// @rt_safe Checks `counter` and remembers it unless the frame is a duplicate.
  /// `lost` receives the number of frames missing in between (kLost only).
  [[nodiscard]] E2eStatus check(std::uint8_t counter, std::uint32_t& lost) noexcept {
    lost = 0;
    if (!seen_) {
      seen_ = true;
      last_ = counter;
      return E2eStatus::kFirst;
    }
    const std::uint16_t delta = static_cast<std::uint16_t>((counter + modulus_ - last_) % modulus_);
    if (delta == 0) return E2eStatus::kRepeated;
    last_ = counter;
    if (delta == 1) return E2eStatus::kOk;
    lost = delta - 1U;
    return E2eStatus::kLost;
  }
  void reset() noexcept { seen_ = false; }

 private:
  std::uint16_t modulus_ = 256;
  std::uint8_t last_ = 0;
  bool seen_ = false;
};

}  // namespace tcss::drivers

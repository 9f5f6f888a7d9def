// A CAN or CAN FD frame as tcss moves it between buses, rings and logs. Trivially copyable,
// fixed size, no allocation.
#pragma once

#include <array>
#include <cstdint>
#include <cstring>
#include <type_traits>

namespace tcss::hal {

inline constexpr std::uint8_t kCanMaxDlen = 8;     ///< classical CAN payload
inline constexpr std::uint8_t kCanFdMaxDlen = 64;  ///< CAN FD payload

/// Frame flags (bit set in CanFrame::flags).
enum CanFrameFlag : std::uint8_t {
  kFlagFd = 1u << 0,        ///< CAN FD frame (payload up to 64 bytes)
  kFlagBrs = 1u << 1,       ///< FD bit rate switch (CANFD_BRS)
  kFlagEsi = 1u << 2,       ///< FD error state indicator (CANFD_ESI)
  kFlagExtended = 1u << 3,  ///< 29-bit identifier
  kFlagRtr = 1u << 4,       ///< remote transmission request (classical only)
  kFlagError = 1u << 5,     ///< error frame (CAN_ERR_FLAG); id holds the error class bits
  kFlagEcho = 1u << 6,      ///< this node sent the frame (own message received back)
};

struct CanFrame {
  std::uint32_t id = 0;  ///< 11- or 29-bit identifier, without EFF/RTR/ERR flag bits
  std::uint8_t len =
      0;  ///< payload length in bytes (0..8 classical, FD: 0..8,12,16,20,24,32,48,64)
  std::uint8_t flags = 0;
  std::uint8_t reserved[2] = {0, 0};
  std::int64_t t_rx_ns = 0;  ///< receive timestamp, CLOCK_MONOTONIC (kernel's when available)
  std::array<std::uint8_t, kCanFdMaxDlen> data{};

  [[nodiscard]] bool is_fd() const noexcept { return (flags & kFlagFd) != 0; }
  [[nodiscard]] bool is_extended() const noexcept { return (flags & kFlagExtended) != 0; }
  [[nodiscard]] bool is_error() const noexcept { return (flags & kFlagError) != 0; }

  /// Same id, flags (ignoring echo) and payload; timestamps are not compared.
  [[nodiscard]] bool same_content(const CanFrame& o) const noexcept {
    constexpr std::uint8_t kMask = static_cast<std::uint8_t>(~kFlagEcho);
    return id == o.id && len == o.len && (flags & kMask) == (o.flags & kMask) &&
           std::memcmp(data.data(), o.data.data(), len) == 0;
  }
};
static_assert(std::is_trivially_copyable_v<CanFrame>);
static_assert(sizeof(CanFrame) == 80);

/// True for the payload lengths CAN FD allows (DLC 0..15 map to these).
[[nodiscard]] constexpr bool valid_fd_len(std::uint8_t len) noexcept {
  return len <= 8 || len == 12 || len == 16 || len == 20 || len == 24 || len == 32 || len == 48 ||
         len == 64;
}

/// The smallest valid CAN FD length holding `len` bytes.
[[nodiscard]] constexpr std::uint8_t fd_len_round_up(std::uint8_t len) noexcept {
  constexpr std::uint8_t kLens[] = {8, 12, 16, 20, 24, 32, 48, 64};
  for (std::uint8_t l : kLens) {
    if (len <= l) return len <= 8 ? len : l;
  }
  return 64;
}

}  // namespace tcss::hal

// How a driver declares its wire: one FrameSpec per CAN ID and one SignalSpec per field.
// docs/tcss.dbc must say the same; tests/unit/dbc_test.cpp keeps the two in step.
#pragma once

#include <cstdint>

namespace tcss::drivers {

enum class BusId : std::uint8_t { kSensor = 0, kController = 1, kAxes = 2 };
inline constexpr int kBusCount = 3;

struct FrameSpec {
  const char* name;  ///< message name in the .dbc
  std::uint32_t id;  ///< 11-bit CAN ID
  std::uint8_t len;  ///< payload bytes
  bool fd;           ///< CAN FD frame
  BusId bus;
  const char* sender;       ///< transmitting node in the .dbc
  std::uint16_t data_id;    ///< E2E data ID entering the CRC
  std::uint32_t period_us;  ///< nominal period, for the bus budget (0: event-driven)
};

struct SignalSpec {
  const char* name;
  std::uint16_t start_bit;  ///< little-endian (Intel) start bit, as in the .dbc
  std::uint8_t bits;
  bool is_signed;
  double factor;
};

}  // namespace tcss::drivers

// The infrared sensor boards on the sensor bus (classical CAN, 1 Mbit/s, default vcan0).
// Each board sits on an arm shell and carries up to 16 Sharp GP2Y0A21YK spots (8–80 cm,
// one measurement per 38 ± 10 ms, about 26 Hz). A board sends a reading frame whenever spots
// have new measurements (up to two readings per frame) and a status frame every 40 ms.
//
// Wire (docs/can-frames.md, docs/tcss.dbc):
//   0x300 + b  IrReading<b>  board b → tcss, event-driven (b = 0..31)
//     byte 0  CRC-8/SAE-J1850 (E2E classical profile, data ID 0x3000 + b)
//     byte 1  bits 0..3 counter (+1 per frame of this ID, mod 16), bits 4..7 board status
//             (IrStatusBit)
//     byte 2  spot index of reading A (0..15)
//     byte 3..4  distance of A, uint16 mm, or a code (IrCode)
//     byte 5  spot index of reading B, 0xFF when the frame carries one reading
//     byte 6..7  distance of B (as A; 0xFFFF when absent)
//   0x340 + b  IrStatus<b>   board b → tcss, every 40 ms
//     byte 0  CRC-8 (data ID 0x3400 + b), byte 1 counter (mod 16) | status << 4
//     byte 2  spots fitted (1..16), byte 3 firmware version,
//     byte 4..5  supply voltage, uint16 mV, byte 6 temperature, int8 °C, byte 7 reserved (0)
#pragma once

#include <cstdint>

#include "drivers/e2e/frame_spec.hpp"
#include "drivers/joint_stream/joint_frame.hpp"
#include "hal/can_frame.hpp"

namespace tcss::drivers::ir_board {

inline constexpr int kMaxBoards = 32;
inline constexpr int kMaxSpotsPerBoard = 16;
inline constexpr std::uint32_t kReadingBaseId = 0x300;
inline constexpr std::uint32_t kStatusBaseId = 0x340;
inline constexpr std::uint16_t kReadingDataIdBase = 0x3000;
inline constexpr std::uint16_t kStatusDataIdBase = 0x3400;
/// Receive filter of the sensor bus: 0x300..0x37F (readings and status of all boards).
inline constexpr std::uint32_t kFilterId = 0x300;
inline constexpr std::uint32_t kFilterMask = 0x780;
inline constexpr std::uint32_t kStatusPeriodUs = 40'000;

/// The Sharp GP2Y0A21YK's measuring range.
inline constexpr std::uint16_t kRangeMinMm = 80;
inline constexpr std::uint16_t kRangeMaxMm = 800;

/// Distance codes beyond the millimetre range.
enum IrCode : std::uint16_t {
  kNothingInRange = 0xFFFF,  ///< no object within 80 cm
  kTooClose = 0xFFFE,        ///< an object nearer than 8 cm: the Sharp's output is ambiguous
  kSpotFault = 0xFFFD,       ///< the spot's reading is invalid (open circuit, saturated)
};

enum IrStatusBit : std::uint8_t {
  kStatusSupplyLow = 1u << 0,
  kStatusSpotFault = 1u << 1,  ///< at least one spot reports kSpotFault
  kStatusOverTemp = 1u << 2,
  kStatusReset = 1u << 3,  ///< first frames after a board reset
};

/// One spot reading: a distance in mm (kRangeMinMm..kRangeMaxMm) or an IrCode.
struct SpotReading {
  std::uint8_t spot = 0;
  std::uint16_t distance = kNothingInRange;

  [[nodiscard]] bool has_distance() const noexcept {
    return distance >= kRangeMinMm && distance <= kRangeMaxMm;
  }
};

struct ReadingFrame {
  std::uint8_t board = 0;
  std::uint8_t counter = 0;  ///< 0..15
  std::uint8_t status = 0;   ///< IrStatusBit
  std::uint8_t count = 1;    ///< readings carried (1 or 2)
  SpotReading reading[2]{};
};

struct StatusFrame {
  std::uint8_t board = 0;
  std::uint8_t counter = 0;
  std::uint8_t status = 0;
  std::uint8_t spots = 0;
  std::uint8_t firmware = 0;
  std::uint16_t supply_mv = 0;
  std::int8_t temperature_c = 0;
};

enum class IrFrameKind : std::uint8_t { kNone, kReading, kStatus };

/// @rt_safe Which board frame an ID is, and the board number.
[[nodiscard]] IrFrameKind classify(std::uint32_t can_id, std::uint8_t& board) noexcept;

/// @rt_safe Encoders refuse (kOutOfRange) a board ≥ kMaxBoards, a spot ≥ 16, a count other
/// than 1 or 2, a distance that is neither in range nor a code, and status bits above 0x0F.
[[nodiscard]] CodecStatus encode_reading(const ReadingFrame& r, hal::CanFrame& out) noexcept;
[[nodiscard]] CodecStatus encode_status(const StatusFrame& s, hal::CanFrame& out) noexcept;
/// @rt_safe Decoders check ID, length (exactly 8, classical), CRC and ranges.
[[nodiscard]] CodecStatus decode_reading(const hal::CanFrame& f, ReadingFrame& out) noexcept;
[[nodiscard]] CodecStatus decode_status(const hal::CanFrame& f, StatusFrame& out) noexcept;

/// The wire tables for the .dbc check (boards 0 and 1 are listed; the others follow the same
/// layout at ID + b).
inline constexpr FrameSpec kFrames[] = {
    {"IrReading0", kReadingBaseId + 0, 8, false, BusId::kSensor, "SensorBoard",
     kReadingDataIdBase + 0, 0},
    {"IrReading1", kReadingBaseId + 1, 8, false, BusId::kSensor, "SensorBoard",
     kReadingDataIdBase + 1, 0},
    {"IrStatus0", kStatusBaseId + 0, 8, false, BusId::kSensor, "SensorBoard", kStatusDataIdBase + 0,
     kStatusPeriodUs},
    {"IrStatus1", kStatusBaseId + 1, 8, false, BusId::kSensor, "SensorBoard", kStatusDataIdBase + 1,
     kStatusPeriodUs},
};

inline constexpr SignalSpec kReadingSignals[] = {
    {"CRC", 0, 8, false, 1.0},     {"Counter", 8, 4, false, 1.0}, {"Status", 12, 4, false, 1.0},
    {"SpotA", 16, 8, false, 1.0},  {"DistA", 24, 16, false, 1.0}, {"SpotB", 40, 8, false, 1.0},
    {"DistB", 48, 16, false, 1.0},
};
inline constexpr SignalSpec kStatusSignals[] = {
    {"CRC", 0, 8, false, 1.0},    {"Counter", 8, 4, false, 1.0},   {"Status", 12, 4, false, 1.0},
    {"Spots", 16, 8, false, 1.0}, {"Firmware", 24, 8, false, 1.0}, {"SupplyMv", 32, 16, false, 1.0},
    {"TempC", 48, 8, true, 1.0},
};

}  // namespace tcss::drivers::ir_board

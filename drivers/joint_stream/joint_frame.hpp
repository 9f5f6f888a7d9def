// The joint-stream frame family: one arm's 7 joint positions and velocities in one 64-byte
// CAN FD frame. Used for the controller's set points (q_ref_ic, qdot_ref_ic), the firmware's
// set points to the axes computer (q_ref, qdot_ref) and the axes computer's feedback
// (measured q, qdot). docs/can-frames.md and docs/tcss.dbc describe the same layout.
//
//   byte  0..1   CRC-16 (E2E FD profile, drivers/e2e/e2e.hpp), little endian
//   byte  2      counter, +1 per frame of this CAN ID, wraps at 256
//   byte  3      flags (JointFrameFlag)
//   byte  4..7   seq: uint32 cycle number of the stream's origin (the main computer's 4 ms
//                cycle for set points, carried through unchanged; the axes cycle for feedback)
//   byte  8..35  q[0..6]    int32 little endian, 1 µrad per bit  (±2147 rad)
//   byte 36..63  qdot[0..6] int32 little endian, 1 µrad/s per bit
#pragma once

#include <array>
#include <cstdint>

#include "drivers/e2e/frame_spec.hpp"
#include "hal/can_frame.hpp"

namespace tcss::drivers {

inline constexpr int kStreamJoints = 7;
inline constexpr std::uint8_t kJointFrameLen = 64;
inline constexpr double kJointPosLsbRad = 1e-6;
inline constexpr double kJointVelLsbRadS = 1e-6;
/// Plausibility limits enforced by encode and decode: larger magnitudes are never sent and a
/// received one is rejected as out of range. They bound the wire, not the robot (whose joint
/// limits are far tighter and checked by the control law).
inline constexpr double kJointPosMaxAbsRad = 4.0 * 3.14159265358979323846;
inline constexpr double kJointVelMaxAbsRadS = 20.0;

enum JointFrameFlag : std::uint8_t {
  kJointHold = 1u << 0,      ///< set point held by the safety supervisor (zero velocity)
  kJointModified = 1u << 1,  ///< set point modified by the evasion law (not the controller's)
  kJointPosLimit = 1u << 2,  ///< feedback: a joint is at/over its position limit
  kJointVelLimit = 1u << 3,  ///< feedback: a joint velocity limit was exceeded
  kJointAccLimit = 1u << 4,  ///< feedback: a joint acceleration limit was exceeded
  kJointFault = 1u << 5,     ///< feedback: the axes computer reports a fault
};

/// The fields of every joint-stream frame, as the .dbc declares them.
inline constexpr SignalSpec kJointFrameSignals[] = {
    {"CRC", 0, 16, false, 1.0},   {"Counter", 16, 8, false, 1.0}, {"Flags", 24, 8, false, 1.0},
    {"Seq", 32, 32, false, 1.0},  {"Q0", 64, 32, true, 1e-6},     {"Q1", 96, 32, true, 1e-6},
    {"Q2", 128, 32, true, 1e-6},  {"Q3", 160, 32, true, 1e-6},    {"Q4", 192, 32, true, 1e-6},
    {"Q5", 224, 32, true, 1e-6},  {"Q6", 256, 32, true, 1e-6},    {"Qd0", 288, 32, true, 1e-6},
    {"Qd1", 320, 32, true, 1e-6}, {"Qd2", 352, 32, true, 1e-6},   {"Qd3", 384, 32, true, 1e-6},
    {"Qd4", 416, 32, true, 1e-6}, {"Qd5", 448, 32, true, 1e-6},   {"Qd6", 480, 32, true, 1e-6},
};

/// Decoded content, in SI units, plus the raw integers (pass-through forwards these).
struct JointSample {
  std::uint32_t seq = 0;
  std::uint8_t flags = 0;
  std::uint8_t counter = 0;
  std::array<std::int32_t, kStreamJoints> q_urad{};
  std::array<std::int32_t, kStreamJoints> qdot_urad_s{};

  [[nodiscard]] double q_rad(int i) const noexcept { return q_urad[i] * kJointPosLsbRad; }
  [[nodiscard]] double qdot_rad_s(int i) const noexcept {
    return qdot_urad_s[i] * kJointVelLsbRadS;
  }
};

enum class CodecStatus : std::uint8_t {
  kOk,
  kUnknownId,   ///< the frame's ID is not one this decoder handles
  kBadLength,   ///< not a 64-byte FD frame
  kBadCrc,      ///< CRC mismatch
  kOutOfRange,  ///< a value outside the plausibility limits (or NaN on encode)
  kReserved,    ///< reserved flag bits set
};

/// @rt_safe Quantises SI values into a sample (round to nearest LSB). kOutOfRange for NaN,
/// Inf or magnitudes over the plausibility limits; `out` is then unchanged.
[[nodiscard]] CodecStatus make_joint_sample(const double* q_rad, const double* qdot_rad_s,
                                            std::uint32_t seq, std::uint8_t flags,
                                            JointSample& out) noexcept;

/// @rt_safe Packs `s` (its counter included) into a 64-byte FD frame with id `can_id`;
/// data_id enters the CRC. kOutOfRange if a raw value exceeds the plausibility limits.
[[nodiscard]] CodecStatus encode_joint_frame(std::uint32_t can_id, std::uint16_t data_id,
                                             const JointSample& s, hal::CanFrame& out) noexcept;

/// @rt_safe Validates length, CRC, reserved bits and ranges, and unpacks. The counter is
/// returned in s.counter; checking its sequence is the link's job (E2eCounterCheck).
[[nodiscard]] CodecStatus decode_joint_frame(const hal::CanFrame& f, std::uint16_t data_id,
                                             JointSample& s) noexcept;

}  // namespace tcss::drivers

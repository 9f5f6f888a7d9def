// The axes-computer link on the axes bus (CAN FD, default vcan2).
//
// Wire (docs/can-frames.md, docs/tcss.dbc):
//   0x080 AxesSetpointL  tcss → axes computer, every 4 ms: left arm  q_ref, qdot_ref
//   0x081 AxesSetpointR  tcss → axes computer, every 4 ms: right arm q_ref, qdot_ref
//   0x090 AxesFeedbackL  axes computer → tcss, every 4 ms: left arm  measured q, qdot, status
//   0x091 AxesFeedbackR  axes computer → tcss, every 4 ms: right arm measured q, qdot, status
// All four use the joint-stream layout (drivers/joint_stream/joint_frame.hpp). Set points
// have the higher priority (lower IDs).
#pragma once

#include <array>
#include <cstdint>

#include "drivers/e2e/frame_spec.hpp"
#include "drivers/joint_stream/joint_stream_rx.hpp"

namespace tcss::drivers::axes {

inline constexpr std::uint32_t kSetpointLeftId = 0x080;
inline constexpr std::uint32_t kSetpointRightId = 0x081;
inline constexpr std::uint32_t kFeedbackLeftId = 0x090;
inline constexpr std::uint32_t kFeedbackRightId = 0x091;
inline constexpr std::uint16_t kSetpointLeftDataId = 0x2080;
inline constexpr std::uint16_t kSetpointRightDataId = 0x2081;
inline constexpr std::uint16_t kFeedbackLeftDataId = 0x2090;
inline constexpr std::uint16_t kFeedbackRightDataId = 0x2091;
/// Receive filters: the firmware takes 0x090..0x09F, the axes computer 0x080..0x08F.
inline constexpr std::uint32_t kFeedbackFilterId = 0x090;
inline constexpr std::uint32_t kSetpointFilterId = 0x080;
inline constexpr std::uint32_t kFilterMask = 0x7F0;

inline constexpr FrameSpec kFrames[] = {
    {"AxesSetpointL", kSetpointLeftId, 64, true, BusId::kAxes, "TCSS", kSetpointLeftDataId, 4000},
    {"AxesSetpointR", kSetpointRightId, 64, true, BusId::kAxes, "TCSS", kSetpointRightDataId, 4000},
    {"AxesFeedbackL", kFeedbackLeftId, 64, true, BusId::kAxes, "AxesComputer", kFeedbackLeftDataId,
     4000},
    {"AxesFeedbackR", kFeedbackRightId, 64, true, BusId::kAxes, "AxesComputer",
     kFeedbackRightDataId, 4000},
};

/// tcss's side: sends set points (one counter per arm), receives feedback.
class AxesLink {
 public:
  explicit AxesLink(StreamTimeouts timeouts = {}) noexcept
      : feedback_(kFeedbackLeftId, kFeedbackRightId, kFeedbackLeftDataId, kFeedbackRightDataId,
                  timeouts) {}

  /// @rt_safe Encodes the set point of `arm` with the next counter value.
  [[nodiscard]] CodecStatus encode_setpoint(int arm, JointSample s, hal::CanFrame& out) noexcept {
    s.counter = tx_counter_[arm];
    const CodecStatus st =
        encode_joint_frame(arm == 0 ? kSetpointLeftId : kSetpointRightId,
                           arm == 0 ? kSetpointLeftDataId : kSetpointRightDataId, s, out);
    if (st == CodecStatus::kOk) ++tx_counter_[arm];
    return st;
  }

  /// @rt_safe True if the frame was this link's; false for an unknown ID.
  bool on_frame(const hal::CanFrame& f) noexcept {
    if (!feedback_.owns(f.id)) return false;
    (void)feedback_.on_frame(f);
    return true;
  }
  void update(std::int64_t t_ns) noexcept { feedback_.update(t_ns); }

  [[nodiscard]] JointStreamRx& feedback() noexcept { return feedback_; }
  [[nodiscard]] const JointStreamRx& feedback() const noexcept { return feedback_; }

 private:
  JointStreamRx feedback_;
  std::array<std::uint8_t, 2> tx_counter_{0, 0};
};

}  // namespace tcss::drivers::axes

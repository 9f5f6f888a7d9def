// The controller (main computer) link on the controller bus (CAN FD, default vcan1).
//
// Wire (docs/can-frames.md, docs/tcss.dbc):
//   0x100 CtrlSetpointL  main computer → tcss, every 4 ms: left arm  q_ref_ic, qdot_ref_ic
//   0x101 CtrlSetpointR  main computer → tcss, every 4 ms: right arm q_ref_ic, qdot_ref_ic
//   0x110..0x11F reserved for the Instruction / value / string channels (chapter 4.2.1).
// Layout of both: the joint-stream frame (drivers/joint_stream/joint_frame.hpp).
#pragma once

#include <cstdint>

#include "drivers/e2e/frame_spec.hpp"
#include "drivers/joint_stream/joint_stream_rx.hpp"

namespace tcss::drivers::controller {

inline constexpr std::uint32_t kSetpointLeftId = 0x100;
inline constexpr std::uint32_t kSetpointRightId = 0x101;
inline constexpr std::uint16_t kSetpointLeftDataId = 0x1100;
inline constexpr std::uint16_t kSetpointRightDataId = 0x1101;
/// Receive filter for the controller bus: 0x100..0x11F.
inline constexpr std::uint32_t kFilterId = 0x100;
inline constexpr std::uint32_t kFilterMask = 0x7E0;

inline constexpr FrameSpec kFrames[] = {
    {"CtrlSetpointL", kSetpointLeftId, 64, true, BusId::kController, "MainComputer",
     kSetpointLeftDataId, 4000},
    {"CtrlSetpointR", kSetpointRightId, 64, true, BusId::kController, "MainComputer",
     kSetpointRightDataId, 4000},
};

/// The set-point stream from the main computer (both arms).
class ControllerLink {
 public:
  explicit ControllerLink(StreamTimeouts timeouts = {}) noexcept
      : setpoints_(kSetpointLeftId, kSetpointRightId, kSetpointLeftDataId, kSetpointRightDataId,
                   timeouts) {}

  /// @rt_safe True if the frame was this link's (valid or not); false for an unknown ID.
  bool on_frame(const hal::CanFrame& f) noexcept {
    if (!setpoints_.owns(f.id)) return false;
    (void)setpoints_.on_frame(f);
    return true;
  }
  /// @rt_safe
  void update(std::int64_t t_ns) noexcept { setpoints_.update(t_ns); }

  [[nodiscard]] JointStreamRx& setpoints() noexcept { return setpoints_; }
  [[nodiscard]] const JointStreamRx& setpoints() const noexcept { return setpoints_; }

 private:
  JointStreamRx setpoints_;
};

}  // namespace tcss::drivers::controller

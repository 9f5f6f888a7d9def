// FrameTap: where the firmware hands every frame it receives or sends for logging. The
// implementation (firmware/frame_recorder) pushes into a lock-free ring drained by the
// telemetry side; a tap must be @rt_safe and never block.
#pragma once

#include "hal/can_frame.hpp"

namespace tcss::firmware {

class FrameTap {
 public:
  virtual ~FrameTap() = default;
  /// @rt_safe Called by the rx task of `bus` for each received frame.
  virtual void on_rx(int bus, const hal::CanFrame& f) noexcept = 0;
  /// @rt_safe Called by the control task for each frame it sent; t_ns is the send time.
  virtual void on_tx(int bus, const hal::CanFrame& f, std::int64_t t_ns) noexcept = 0;
};

}  // namespace tcss::firmware

// EmulatedAxesComputer: the robot's axes computer on the axes bus. It takes tcss's set points
// (q_ref, qdot_ref) for both arms, follows them as an ideal position servo (the measured
// position of a cycle is the last set point received), checks joint position and velocity
// limits, and reports measured positions, velocities and limit flags every 4 ms.
#pragma once

#include <array>
#include <cstdint>

#include "drivers/joint_stream/joint_stream_rx.hpp"
#include "hal/can_bus.hpp"

namespace tcss::sim {

struct AxesLimits {
  std::array<std::array<double, 7>, 2> q_min_rad{};
  std::array<std::array<double, 7>, 2> q_max_rad{};
  std::array<std::array<double, 7>, 2> qdot_max_rad_s{};
};

/// Generous limits (±2.9 rad, 3 rad/s) for streams without a robot model.
AxesLimits default_axes_limits() noexcept;

class EmulatedAxesComputer {
 public:
  explicit EmulatedAxesComputer(const AxesLimits& lim) noexcept;

  /// @rt_safe Takes one frame from the axes bus; returns true if it was a valid set point.
  bool on_frame(const hal::CanFrame& f) noexcept;
  /// @rt_safe Ends axes cycle `seq`: sends feedback for both arms. Returns frames sent.
  int step(std::uint32_t seq, std::int64_t t_ns, hal::CanBus& bus) noexcept;

  [[nodiscard]] const drivers::JointStreamRx& setpoints() const noexcept { return rx_; }
  [[nodiscard]] drivers::JointStreamRx& setpoints() noexcept { return rx_; }
  [[nodiscard]] std::uint64_t limit_violations() const noexcept { return violations_; }
  [[nodiscard]] std::uint64_t feedback_sent() const noexcept { return sent_; }

 private:
  AxesLimits lim_;
  drivers::JointStreamRx rx_;
  std::array<std::uint8_t, 2> counter_{0, 0};
  std::uint64_t violations_ = 0;
  std::uint64_t sent_ = 0;
};

}  // namespace tcss::sim

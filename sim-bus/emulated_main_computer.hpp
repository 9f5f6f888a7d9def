// EmulatedMainComputer: the robot controller's main computer as tcss sees it on the
// controller bus. This first version streams a smooth joint trajectory for both arms every
// 4 ms (q_ref_ic, qdot_ref_ic): each joint follows q0 + A·sin(2π f t + φ), well inside the
// joint limits, with its exact derivative as the velocity reference. Pure stepping logic: the
// caller decides the time (real-time main or lockstep).
#pragma once

#include <array>
#include <cstdint>

#include "drivers/joint_stream/joint_frame.hpp"
#include "hal/can_bus.hpp"

namespace tcss::sim {

struct TrajectoryParams {
  std::array<std::array<double, 7>, 2> q0_rad{};
  std::array<std::array<double, 7>, 2> amplitude_rad{};
  std::array<std::array<double, 7>, 2> freq_hz{};
  std::array<std::array<double, 7>, 2> phase_rad{};
};

/// A gentle default: amplitudes 0.05–0.2 rad at 0.1–0.3 Hz around a YuMi-like home pose.
TrajectoryParams default_trajectory() noexcept;

class EmulatedMainComputer {
 public:
  explicit EmulatedMainComputer(const TrajectoryParams& p) noexcept : p_(p) {}

  /// @rt_safe Sends cycle `seq`'s set points for both arms (time t_s since the stream began).
  /// Returns the number of frames sent (0..2); failures are counted.
  int step(std::uint32_t seq, double t_s, hal::CanBus& bus) noexcept;

  /// The set point of `arm` at time t_s (what step() sends, before quantisation).
  void reference(int arm, double t_s, double* q_rad, double* qdot_rad_s) const noexcept;

  [[nodiscard]] const drivers::JointSample& last_sent(int arm) const noexcept { return last_[arm]; }
  [[nodiscard]] std::uint64_t sent() const noexcept { return sent_; }
  [[nodiscard]] std::uint64_t send_failures() const noexcept { return failures_; }

 private:
  TrajectoryParams p_;
  std::array<std::uint8_t, 2> counter_{0, 0};
  std::array<drivers::JointSample, 2> last_{};
  std::uint64_t sent_ = 0;
  std::uint64_t failures_ = 0;
};

}  // namespace tcss::sim

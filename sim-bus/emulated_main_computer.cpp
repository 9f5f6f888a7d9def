#include "sim/emulated_main_computer.hpp"

#include <cmath>

#include "drivers/controller/controller_link.hpp"
#include "sim/joint_stream_tx.hpp"

namespace tcss::sim {

namespace ctl = drivers::controller;

TrajectoryParams default_trajectory() noexcept {
  TrajectoryParams p;
  // Home pose close to YuMi's calibration-like posture, mirrored for the right arm.
  constexpr std::array<double, 7> kHome = {0.0, -2.2, 0.7, 0.3, 0.0, 0.7, 0.0};
  for (int arm = 0; arm < 2; ++arm) {
    const double sign = arm == 0 ? 1.0 : -1.0;
    for (int j = 0; j < 7; ++j) {
      p.q0_rad[arm][j] = (j == 0 || j == 2 || j == 4 || j == 6) ? sign * kHome[j] : kHome[j];
      p.amplitude_rad[arm][j] = 0.05 + 0.025 * j;
      p.freq_hz[arm][j] = 0.1 + 0.03 * j;
      p.phase_rad[arm][j] = 0.4 * j + arm * 1.0;
    }
  }
  return p;
}

void EmulatedMainComputer::reference(int arm, double t_s, double* q_rad,
                                     double* qdot_rad_s) const noexcept {
  constexpr double kTwoPi = 6.283185307179586;
  for (int j = 0; j < 7; ++j) {
    const double w = kTwoPi * p_.freq_hz[arm][j];
    const double ph = w * t_s + p_.phase_rad[arm][j];
    q_rad[j] = p_.q0_rad[arm][j] + p_.amplitude_rad[arm][j] * std::sin(ph);
    qdot_rad_s[j] = p_.amplitude_rad[arm][j] * w * std::cos(ph);
  }
}

int EmulatedMainComputer::step(std::uint32_t seq, double t_s, hal::CanBus& bus) noexcept {
  int sent = 0;
  for (int arm = 0; arm < 2; ++arm) {
    double q[7];
    double qd[7];
    reference(arm, t_s, q, qd);
    drivers::JointSample s;
    if (drivers::make_joint_sample(q, qd, seq, 0, s) != drivers::CodecStatus::kOk) {
      ++failures_;
      continue;
    }
    if (send_joint_frame(bus, arm == 0 ? ctl::kSetpointLeftId : ctl::kSetpointRightId,
                         arm == 0 ? ctl::kSetpointLeftDataId : ctl::kSetpointRightDataId, s,
                         counter_[arm])) {
      last_[arm] = s;
      ++sent_;
      ++sent;
    } else {
      ++failures_;
    }
  }
  return sent;
}

}  // namespace tcss::sim

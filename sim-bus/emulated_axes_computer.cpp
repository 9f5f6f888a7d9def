#include "sim/emulated_axes_computer.hpp"

#include "drivers/axes/axes_link.hpp"
#include "sim/joint_stream_tx.hpp"

namespace tcss::sim {

namespace ax = drivers::axes;

AxesLimits default_axes_limits() noexcept {
  AxesLimits l;
  for (int arm = 0; arm < 2; ++arm) {
    for (int j = 0; j < 7; ++j) {
      l.q_min_rad[arm][j] = -2.9;
      l.q_max_rad[arm][j] = 2.9;
      l.qdot_max_rad_s[arm][j] = 3.0;
    }
  }
  // YuMi's joint 2 reaches further back than the others.
  l.q_min_rad[0][1] = l.q_min_rad[1][1] = -2.5;
  l.q_max_rad[0][1] = l.q_max_rad[1][1] = 0.75;
  return l;
}

EmulatedAxesComputer::EmulatedAxesComputer(const AxesLimits& lim) noexcept
    : lim_(lim),
      rx_(ax::kSetpointLeftId, ax::kSetpointRightId, ax::kSetpointLeftDataId,
          ax::kSetpointRightDataId) {}

bool EmulatedAxesComputer::on_frame(const hal::CanFrame& f) noexcept {
  if (!rx_.owns(f.id)) return false;
  return rx_.on_frame(f) == drivers::CodecStatus::kOk;
}

int EmulatedAxesComputer::step(std::uint32_t seq, std::int64_t t_ns, hal::CanBus& bus) noexcept {
  rx_.update(t_ns);
  int sent = 0;
  for (int arm = 0; arm < 2; ++arm) {
    if (!rx_.has_latest(arm)) continue;  // nothing to follow yet: stay silent
    drivers::JointSample s = rx_.latest(arm);
    std::uint8_t flags = 0;
    for (int j = 0; j < 7; ++j) {
      const double q = s.q_rad(j);
      const double qd = s.qdot_rad_s(j);
      if (q < lim_.q_min_rad[arm][j] || q > lim_.q_max_rad[arm][j])
        flags |= drivers::kJointPosLimit;
      if (qd > lim_.qdot_max_rad_s[arm][j] || qd < -lim_.qdot_max_rad_s[arm][j]) {
        flags |= drivers::kJointVelLimit;
      }
    }
    if (flags != 0) ++violations_;
    s.seq = seq;
    s.flags = flags;
    if (send_joint_frame(bus, arm == 0 ? ax::kFeedbackLeftId : ax::kFeedbackRightId,
                         arm == 0 ? ax::kFeedbackLeftDataId : ax::kFeedbackRightDataId, s,
                         counter_[arm])) {
      ++sent_;
      ++sent;
    }
  }
  rx_.clear_tick();
  return sent;
}

}  // namespace tcss::sim

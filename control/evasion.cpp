#include "control/evasion.hpp"

#include <cmath>

namespace tcss::control {

void evaluate_arm_danger(const ArmKinematics& arm, std::span<const Vec3> obstacles, double k1,
                         ArmDanger& out) noexcept {
  out.cdf_max = 0.0;
  out.link_max = -1;
  for (int i = 0; i < kLinks; ++i) {
    link_force(arm.links[static_cast<std::size_t>(i)], obstacles, k1,
               out.links[static_cast<std::size_t>(i)]);
    const LinkForce& f = out.links[static_cast<std::size_t>(i)];
    if (f.argmax >= 0 && (out.link_max < 0 || f.cdf_max > out.cdf_max)) {
      out.cdf_max = f.cdf_max;
      out.link_max = i;
    }
  }
}

JointVec evasive_torques(const ArmKinematics& arm, const ArmDanger& danger) noexcept {
  JointVec tau = JointVec::Zero();
  for (std::size_t i = 0; i < static_cast<std::size_t>(kLinks); ++i) {
    const Vec3& F = danger.links[i].force;
    // A link without force adds exact zeros (its Jacobians are finite): skipped, the sum is
    // the same bit for bit. Without obstacles no link has a force.
    if (F.x() == 0.0 && F.y() == 0.0 && F.z() == 0.0) continue;
    // eq. (3.9): the same force CDF*_{s,i} at both tips of link i
    tau.noalias() += arm.links[i].J_start.transpose() * F;
    tau.noalias() += arm.links[i].J_end.transpose() * F;
  }
  return tau;  // eq. (3.10): tau = sum_i tau_i
}

bool ImpedanceFilter::configure(const JointVec& M_diag, const JointVec& D_diag) noexcept {
  for (int j = 0; j < kJoints; ++j) {
    if (!std::isfinite(M_diag[j]) || !std::isfinite(D_diag[j]) || M_diag[j] < 0.0 ||
        D_diag[j] <= 0.0) {
      return false;
    }
  }
  M_ = M_diag;
  D_ = D_diag;
  return true;
}

const JointVec& ImpedanceFilter::step(const JointVec& tau, double dt_s) noexcept {
  if (!(dt_s > 0.0) || !std::isfinite(dt_s)) return qdot_ev_;
  for (int j = 0; j < kJoints; ++j) {
    const double target = tau[j] / D_[j];
    if (M_[j] == 0.0) {
      qdot_ev_[j] = target;
    } else {
      const double decay = std::exp(-dt_s * D_[j] / M_[j]);  // exact ZOH step of M q'' + D q' = tau
      qdot_ev_[j] = decay * qdot_ev_[j] + (1.0 - decay) * target;
    }
  }
  return qdot_ev_;
}

}  // namespace tcss::control

// Evasive velocities (thesis section 3.2.3): torques from the repulsive forces at both link
// endpoints (eqs. 3.8-3.9) and the mass-damper impedance filter of eq. (3.10) turning them into
// joint velocities qdot_ev. Pure math, allocation-free.
#pragma once

#include <span>

#include "control/arm_types.hpp"
#include "control/danger_field.hpp"

namespace tcss::control {

/// Danger of one arm against an obstacle set: eq. (3.7) per link and the arm's maximum CDF.
struct ArmDanger {
  std::array<LinkForce, kLinks> links{};
  double cdf_max = 0.0;  ///< max over links and obstacles of CDF_i(r_j)
  int link_max = -1;     ///< link holding cdf_max, -1 without obstacles
};

/// Eqs. (3.4)-(3.7) for every link of `arm` against `obstacles`.
/// @rt_safe
void evaluate_arm_danger(const ArmKinematics& arm, std::span<const Vec3> obstacles, double k1,
                         ArmDanger& out) noexcept;

/// Eq. (3.8): tau = J_p^T F for a force F at a point with linear-velocity Jacobian J_p.
/// @rt_safe
[[nodiscard]] inline JointVec point_torque(const PointJacobian& J_p, const Vec3& F) noexcept {
  return J_p.transpose() * F;
}

/// Eq. (3.9) summed over the links as in eq. (3.10): tau = sum_i (J_{i-1,v}^T + J_{i,v}^T)
/// CDF*_{s,i}, with J_{i-1,v} = LinkSegment::J_start and J_{i,v} = LinkSegment::J_end.
/// @rt_safe
[[nodiscard]] JointVec evasive_torques(const ArmKinematics& arm, const ArmDanger& danger) noexcept;

/// Mass-damper impedance filter of eq. (3.10). Read dynamically (the text: M and D "impose the
/// dynamic behaviour", D/M sets the pole), (M s + D) qdot_ev = tau per joint, i.e.
///   M qddot_ev + D qdot_ev = tau,  diagonal M >= 0, D > 0.
/// Discretised exactly for a zero-order-hold tau over the step dt_s:
///   qdot_{k+1} = e^{-dt D/M} qdot_k + (1 - e^{-dt D/M}) tau_k / D,
/// unconditionally stable, with steady state tau/D; M = 0 gives the static qdot = tau/D.
class ImpedanceFilter {
 public:
  /// Returns false (and keeps the previous parameters) unless all M >= 0, D > 0 and finite.
  [[nodiscard]] bool configure(const JointVec& M_diag, const JointVec& D_diag) noexcept;
  /// Sets qdot_ev to zero.
  /// @rt_safe
  void reset() noexcept { qdot_ev_.setZero(); }
  /// One step of length dt_s (> 0; non-positive or non-finite dt keeps the state) with torque
  /// tau held over the step; returns qdot_ev at the end of the step.
  /// @rt_safe
  const JointVec& step(const JointVec& tau, double dt_s) noexcept;
  [[nodiscard]] const JointVec& qdot_ev() const noexcept { return qdot_ev_; }
  [[nodiscard]] const JointVec& M() const noexcept { return M_; }
  [[nodiscard]] const JointVec& D() const noexcept { return D_; }

 private:
  JointVec M_ = JointVec::Constant(1.0);
  JointVec D_ = JointVec::Constant(10.0);
  JointVec qdot_ev_ = JointVec::Zero();
};

}  // namespace tcss::control

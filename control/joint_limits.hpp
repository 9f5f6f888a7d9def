// Joint kinematic limits of section 6.2.1 as bounds on the next joint velocity q̇_{k+1}, the
// decision variable of the chapter-6 QPs (eq. (6.2)):
//
//   position      q_min ≤ q_k + q̇_{k+1}Δt ≤ q_max
//   velocity      q̇_min ≤ q̇_{k+1} ≤ q̇_max
//   acceleration  q̈_min ≤ (q̇_{k+1} − q̇_k)/Δt ≤ q̈_max
//   braking       the position-dependent velocity bound of Fig. 6.1: after the step the joint
//                 must still be able to stop before its limit with the deceleration it has,
//                 q_k + q̇_{k+1}Δt + q̇²_{k+1}/(2a) ≤ q_max (and mirrored at q_min).
//
// The braking bound uses the continuous stopping distance v²/(2a), which bounds the discrete
// one (velocities v − aΔt, v − 2aΔt, … held for Δt each) from above. With it the feasible
// region is invariant: from any state reached under these bounds, the next interval is not
// empty (braking by aΔt keeps the braking bound, see docs/qp-solver.md), so the acceleration
// bound "keeps the next step feasible" as section 6.2.1 asks.
#pragma once

#include <Eigen/Core>
#include <cstdint>

namespace tcss::control {

/// Limits of one joint. Require q_min < q_max, q̇_min ≤ 0 ≤ q̇_max, q̈_min < 0 < q̈_max.
struct KinematicLimits {
  double q_min_rad = 0.0;
  double q_max_rad = 0.0;
  double qd_min_radps = 0.0;
  double qd_max_radps = 0.0;
  double qdd_min_radps2 = 0.0;
  double qdd_max_radps2 = 0.0;
  /// Share (0, 1] of the deceleration the braking bound of Fig. 6.1 plans with. Below 1 a joint
  /// heading for a limit starts braking earlier and more gently, and keeps the rest of its
  /// acceleration for other rows (the viability margin of docs/qp-law.md). The full-deceleration
  /// bound always holds as well, so the feasible region stays invariant.
  double braking_share = 1.0;
  /// Share (0, 1] of the velocity limits the bounds allow. A joint faster than that slows down
  /// with braking_share of its deceleration; the velocity limits themselves always hold.
  double velocity_share = 1.0;
};

/// Interval for q̇_{k+1}.
struct VelocityBounds {
  double lo_radps = 0.0;
  double hi_radps = 0.0;
};

enum class JointBoundStatus : std::uint8_t {
  kOk,             ///< lo ≤ hi: every limit and the braking bound can be met
  kBrakingOnly,    ///< the state is outside the feasible region (e.g. started beyond a limit):
                   ///< lo = hi = the velocity of strongest braking the acceleration allows
  kInvalidLimits,  ///< limits or Δt malformed (NaN, empty ranges, Δt ≤ 0): lo = hi = 0
};

/// Largest v ≥ 0 with vΔt + v²/(2a) ≤ distance (0 when distance ≤ 0): the speed toward a limit
/// `distance` away that still leaves room to stop with deceleration a (Fig. 6.1).
/// @rt_safe
[[nodiscard]] double braking_velocity_limit(double distance_rad, double decel_radps2,
                                            double dt_s) noexcept;

/// Bounds on q̇_{k+1} for one joint at position q_k and velocity q̇_k (the last set point).
/// @rt_safe
[[nodiscard]] JointBoundStatus next_velocity_bounds(const KinematicLimits& limits, double q_rad,
                                                    double qd_radps, double dt_s,
                                                    VelocityBounds& out) noexcept;

/// The same for every joint of a vector (e.g. 7 of one arm, 14 of both, eq. (6.10)/(6.12)):
/// lb/ub get the bounds; returns the worst status over the joints.
/// @rt_safe
template <typename DerivedQ, typename DerivedQd, typename DerivedL, typename DerivedU,
          typename Limits>
[[nodiscard]] JointBoundStatus next_velocity_bounds(const Limits& limits,
                                                    const Eigen::MatrixBase<DerivedQ>& q_rad,
                                                    const Eigen::MatrixBase<DerivedQd>& qd_radps,
                                                    double dt_s, Eigen::MatrixBase<DerivedL>& lb,
                                                    Eigen::MatrixBase<DerivedU>& ub) noexcept {
  JointBoundStatus worst = JointBoundStatus::kOk;
  for (Eigen::Index j = 0; j < q_rad.size(); ++j) {
    VelocityBounds b;
    const JointBoundStatus s =
        next_velocity_bounds(limits[static_cast<std::size_t>(j)], q_rad(j), qd_radps(j), dt_s, b);
    if (static_cast<int>(s) > static_cast<int>(worst)) worst = s;
    lb(j) = b.lo_radps;
    ub(j) = b.hi_radps;
  }
  return worst;
}

/// Bounds on the next joint acceleration q̈_{k+1} for the second-order formulations of
/// section 6.5 (eqs. (6.11)–(6.12)), where the set point of step k+1 integrates q̈ exactly:
///
///   q̇_{k+1} = q̇_k + q̈_{k+1}Δt,   q_{k+1} = q_k + q̇_kΔt + ½q̈_{k+1}Δt² = q_k + ½(q̇_k + q̇_{k+1})Δt
///
/// with the same four limits as next_velocity_bounds(): q̈ within [q̈_min, q̈_max], q̇_{k+1}
/// within [q̇_min, q̇_max], q_{k+1} within [q_min, q_max], and the braking bound of Fig. 6.1
/// q_{k+1} + q̇²_{k+1}/(2a) ≤ q_max (mirrored). Under this integration the braking bound is
/// exactly invariant: braking with −a from (q, v) leaves q + v²/(2a) unchanged, so a state that
/// met the bounds always has a non-empty interval next step. `out` holds q̈ bounds (rad/s²).
/// Statuses as for next_velocity_bounds(); kBrakingOnly gives the acceleration that brings the
/// velocity toward zero as fast as the limits allow.
/// @rt_safe
[[nodiscard]] JointBoundStatus next_acceleration_bounds(const KinematicLimits& limits, double q_rad,
                                                        double qd_radps, double dt_s,
                                                        VelocityBounds& out) noexcept;

/// The same for every joint of a vector; lb/ub get q̈ bounds; returns the worst status.
/// @rt_safe
template <typename DerivedQ, typename DerivedQd, typename DerivedL, typename DerivedU,
          typename Limits>
[[nodiscard]] JointBoundStatus next_acceleration_bounds(
    const Limits& limits, const Eigen::MatrixBase<DerivedQ>& q_rad,
    const Eigen::MatrixBase<DerivedQd>& qd_radps, double dt_s, Eigen::MatrixBase<DerivedL>& lb,
    Eigen::MatrixBase<DerivedU>& ub) noexcept {
  JointBoundStatus worst = JointBoundStatus::kOk;
  for (Eigen::Index j = 0; j < q_rad.size(); ++j) {
    VelocityBounds b;
    const JointBoundStatus s = next_acceleration_bounds(limits[static_cast<std::size_t>(j)],
                                                        q_rad(j), qd_radps(j), dt_s, b);
    if (static_cast<int>(s) > static_cast<int>(worst)) worst = s;
    lb(j) = b.lo_radps;
    ub(j) = b.hi_radps;
  }
  return worst;
}

}  // namespace tcss::control

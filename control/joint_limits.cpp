#include "control/joint_limits.hpp"

#include <algorithm>
#include <cmath>

namespace tcss::control {

double braking_velocity_limit(double distance_rad, double decel_radps2, double dt_s) noexcept {
  if (!(distance_rad > 0.0) || !(decel_radps2 > 0.0) || !(dt_s > 0.0)) return 0.0;
  // v²/(2a) + vΔt − s = 0  →  v = a(−Δt + √(Δt² + 2s/a)), written as 2s / (Δt + √(Δt² + 2s/a))
  // to avoid cancellation when s is small.
  const double root = std::sqrt(dt_s * dt_s + 2.0 * distance_rad / decel_radps2);
  return 2.0 * distance_rad / (dt_s + root);
}

namespace {

bool limits_valid(const KinematicLimits& l, double q_rad, double qd_radps, double dt_s) noexcept {
  return dt_s > 0.0 && l.q_min_rad < l.q_max_rad && l.qd_min_radps <= 0.0 &&
         l.qd_max_radps >= 0.0 && l.qdd_min_radps2 < 0.0 && l.qdd_max_radps2 > 0.0 &&
         std::isfinite(dt_s) && std::isfinite(l.q_min_rad) && std::isfinite(l.q_max_rad) &&
         std::isfinite(l.qd_min_radps) && std::isfinite(l.qd_max_radps) &&
         std::isfinite(l.qdd_min_radps2) && std::isfinite(l.qdd_max_radps2) &&
         std::isfinite(q_rad) && std::isfinite(qd_radps) && l.braking_share > 0.0 &&
         l.braking_share <= 1.0 && l.velocity_share > 0.0 && l.velocity_share <= 1.0;
}

}  // namespace

JointBoundStatus next_velocity_bounds(const KinematicLimits& l, double q_rad, double qd_radps,
                                      double dt_s, VelocityBounds& out) noexcept {
  out = VelocityBounds{};
  if (!limits_valid(l, q_rad, qd_radps, dt_s)) return JointBoundStatus::kInvalidLimits;
  // eq. (6.2), acceleration: q̈_min ≤ (q̇_{k+1} − q̇_k)/Δt ≤ q̈_max.
  const double acc_lo = qd_radps + l.qdd_min_radps2 * dt_s;
  const double acc_hi = qd_radps + l.qdd_max_radps2 * dt_s;
  // eq. (6.2), velocity and position.
  double lo = std::max({l.qd_min_radps, (l.q_min_rad - q_rad) / dt_s, acc_lo});
  double hi = std::min({l.qd_max_radps, (l.q_max_rad - q_rad) / dt_s, acc_hi});
  // Fig. 6.1: toward q_max the joint brakes with q̈_min, toward q_min with q̈_max.
  hi = std::min(hi, braking_velocity_limit(l.q_max_rad - q_rad, -l.qdd_min_radps2, dt_s));
  lo = std::max(lo, -braking_velocity_limit(q_rad - l.q_min_rad, l.qdd_max_radps2, dt_s));
  if (l.velocity_share < 1.0) {
    const double slow_lo = qd_radps + l.braking_share * l.qdd_min_radps2 * dt_s;
    const double slow_hi = qd_radps + l.braking_share * l.qdd_max_radps2 * dt_s;
    hi = std::min(hi, std::max(l.velocity_share * l.qd_max_radps, slow_lo));
    lo = std::max(lo, std::min(l.velocity_share * l.qd_min_radps, slow_hi));
  }
  if (l.braking_share < 1.0) {
    // The gentler envelope, never tighter than the strongest braking the acceleration allows.
    const double s = l.braking_share;
    hi = std::min(
        hi,
        std::max(braking_velocity_limit(l.q_max_rad - q_rad, -s * l.qdd_min_radps2, dt_s), acc_lo));
    lo = std::max(
        lo,
        std::min(-braking_velocity_limit(q_rad - l.q_min_rad, s * l.qdd_max_radps2, dt_s), acc_hi));
  }
  // From a state reached under these bounds lo ≤ hi holds exactly; rounding at the braking
  // boundary may leave lo above hi by a few ulps, which is not a real conflict.
  constexpr double kRoundingRadps = 1e-12;
  if (lo > hi && lo - hi <= kRoundingRadps * (1.0 + std::abs(hi))) lo = hi;
  if (lo <= hi) {
    out.lo_radps = lo;
    out.hi_radps = hi;
    return JointBoundStatus::kOk;
  }
  // Outside the invariant region: brake as hard as the acceleration limits allow.
  const double brake = std::clamp(0.0, acc_lo, acc_hi);
  out.lo_radps = brake;
  out.hi_radps = brake;
  return JointBoundStatus::kBrakingOnly;
}

JointBoundStatus next_acceleration_bounds(const KinematicLimits& l, double q_rad, double qd_radps,
                                          double dt_s, VelocityBounds& out) noexcept {
  out = VelocityBounds{};
  if (!limits_valid(l, q_rad, qd_radps, dt_s)) return JointBoundStatus::kInvalidLimits;
  // Bounds on v = q̇_{k+1}; q_{k+1} = q_k + ½(q̇_k + v)Δt.
  const double acc_lo = qd_radps + l.qdd_min_radps2 * dt_s;
  const double acc_hi = qd_radps + l.qdd_max_radps2 * dt_s;
  const double half = 0.5 * dt_s;
  double lo = std::max({l.qd_min_radps, (l.q_min_rad - q_rad) / half - qd_radps, acc_lo});
  double hi = std::min({l.qd_max_radps, (l.q_max_rad - q_rad) / half - qd_radps, acc_hi});
  // Fig. 6.1 with the trapezoidal step: ½vΔt + v²/(2a) ≤ q_max − q_k − ½q̇_kΔt.
  hi = std::min(
      hi, braking_velocity_limit(l.q_max_rad - q_rad - half * qd_radps, -l.qdd_min_radps2, half));
  lo = std::max(
      lo, -braking_velocity_limit(q_rad - l.q_min_rad + half * qd_radps, l.qdd_max_radps2, half));
  if (l.velocity_share < 1.0) {
    const double slow_lo = qd_radps + l.braking_share * l.qdd_min_radps2 * dt_s;
    const double slow_hi = qd_radps + l.braking_share * l.qdd_max_radps2 * dt_s;
    hi = std::min(hi, std::max(l.velocity_share * l.qd_max_radps, slow_lo));
    lo = std::max(lo, std::min(l.velocity_share * l.qd_min_radps, slow_hi));
  }
  if (l.braking_share < 1.0) {
    const double s = l.braking_share;
    hi = std::min(hi, std::max(braking_velocity_limit(l.q_max_rad - q_rad - half * qd_radps,
                                                      -s * l.qdd_min_radps2, half),
                               acc_lo));
    lo = std::max(lo, std::min(-braking_velocity_limit(q_rad - l.q_min_rad + half * qd_radps,
                                                       s * l.qdd_max_radps2, half),
                               acc_hi));
  }
  // Rounding of q_k near a limit (~1e-16 rad) is amplified by 2/Δt in the braking bound; a gap
  // below 1e-9 rad/s is rounding, not a real conflict.
  constexpr double kRoundingRadps = 1e-9;
  if (lo > hi && lo - hi <= kRoundingRadps) lo = hi;
  if (lo <= hi) {
    out.lo_radps = (lo - qd_radps) / dt_s;
    out.hi_radps = (hi - qd_radps) / dt_s;
    // Keep the acceleration limits exact despite the round trip through velocities.
    out.lo_radps = std::clamp(out.lo_radps, l.qdd_min_radps2, l.qdd_max_radps2);
    out.hi_radps = std::clamp(out.hi_radps, l.qdd_min_radps2, l.qdd_max_radps2);
    if (out.lo_radps > out.hi_radps) out.lo_radps = out.hi_radps;
    return JointBoundStatus::kOk;
  }
  const double brake = std::clamp(-qd_radps / dt_s, l.qdd_min_radps2, l.qdd_max_radps2);
  out.lo_radps = brake;
  out.hi_radps = brake;
  return JointBoundStatus::kBrakingOnly;
}

}  // namespace tcss::control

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

/// Whether braking_velocity_limit(s, a, dt), as computed, is surely at least x, decided without
/// its square root and divisions: then min(x, limit) is x and max(−x, −limit) is −x, and the
/// limit need not be computed. Exact: v = limit(s) solves v²/(2a) + v dt = s and grows with s,
/// so limit ≥ v ⟺ v (2a dt + v) ≤ 2a s. Tested with v = x (1 + 1e-12) against 2a s (1 − 1e-12):
/// the few roundings on either side are far below those margins, so a true answer is never
/// wrong; false only means "compute it".
inline bool braking_limit_at_least(double s, double a, double dt, double x) noexcept {
  if (!(x > 0.0)) return true;                                // the limit is never negative
  if (!(s > 0.0) || !(a > 0.0) || !(dt > 0.0)) return false;  // the limit is 0 there
  const double v = x * (1.0 + 1e-12);
  const double two_a = 2.0 * a;
  return v * (two_a * dt + v) <= two_a * s * (1.0 - 1e-12);
}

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
  // Fig. 6.1 with the trapezoidal step: ½vΔt + v²/(2a) ≤ q_max − q_k − ½q̇_kΔt. Away from the
  // position limits the braking bounds are looser than the others and are not computed
  // (braking_limit_at_least; the same bounds bit for bit).
  const double room_hi = l.q_max_rad - q_rad - half * qd_radps;
  const double room_lo = q_rad - l.q_min_rad + half * qd_radps;
  if (!braking_limit_at_least(room_hi, -l.qdd_min_radps2, half, hi)) {
    hi = std::min(hi, braking_velocity_limit(room_hi, -l.qdd_min_radps2, half));
  }
  if (!braking_limit_at_least(room_lo, l.qdd_max_radps2, half, -lo)) {
    lo = std::max(lo, -braking_velocity_limit(room_lo, l.qdd_max_radps2, half));
  }
  if (l.velocity_share < 1.0) {
    const double slow_lo = qd_radps + l.braking_share * l.qdd_min_radps2 * dt_s;
    const double slow_hi = qd_radps + l.braking_share * l.qdd_max_radps2 * dt_s;
    hi = std::min(hi, std::max(l.velocity_share * l.qd_max_radps, slow_lo));
    lo = std::max(lo, std::min(l.velocity_share * l.qd_min_radps, slow_hi));
  }
  if (l.braking_share < 1.0) {
    const double s = l.braking_share;
    // max(limit, acc_lo) ≥ hi when acc_lo ≥ hi or the limit is (and min(−limit, acc_hi) ≤ lo
    // likewise): hi and lo then stay.
    if (!(acc_lo >= hi) && !braking_limit_at_least(room_hi, -s * l.qdd_min_radps2, half, hi)) {
      hi = std::min(hi,
                    std::max(braking_velocity_limit(room_hi, -s * l.qdd_min_radps2, half), acc_lo));
    }
    if (!(acc_hi <= lo) && !braking_limit_at_least(room_lo, s * l.qdd_max_radps2, half, -lo)) {
      lo = std::max(lo,
                    std::min(-braking_velocity_limit(room_lo, s * l.qdd_max_radps2, half), acc_hi));
    }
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

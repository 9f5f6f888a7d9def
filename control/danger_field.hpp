// Danger field of a link on point obstacles (thesis section 3.2.1-3.2.2): DF of eq. (3.3), the
// cumulative danger CDF_i of eq. (3.4) integrated along link i, its gradient with respect to the
// obstacle position, and the repulsive vectors of eqs. (3.5)-(3.7). Pure math, allocation-free.
//
// Integration (docs/control-core.md, "Danger field"): CDF_i and its gradient are integrated by
// composite Gauss-Legendre rules whose order is chosen from the geometry (at most 36, typically
// 4-12 integrand evaluations per obstacle; fewer the farther the obstacle is in link lengths).
// Near the link the integration variable is u with s = s* + h sinh(u) (s* the foot of the
// obstacle on the link line, h its distance from the line in link-length units), which removes
// the 1/|d|^k peak; the kink of |v(s)| where the interpolated velocity passes near zero is removed
// by subtracting its first-order product with the distance factor, integrated in closed form.
// Relative error <= 1e-4 (tested: worst 1.2e-5) wherever the obstacle is at least
// kDangerMinDistance_m from the segment. Closer obstacles are evaluated on the surface of that
// tube (see link_cdf): finite, continuous, never NaN or Inf.
#pragma once

#include <span>

#include "control/arm_types.hpp"

namespace tcss::control {

/// Obstacles closer than this to a link segment are evaluated at this distance (finite result).
inline constexpr double kDangerMinDistance_m = 0.01;

/// CDF_i at one obstacle point and its gradient with respect to that point.
struct CdfSample {
  double cdf = 0.0;              ///< CDF_i(r_o), eq. (3.4)
  Vec3 gradient = Vec3::Zero();  ///< ∇_{r_o} CDF_i
  bool clamped = false;          ///< obstacle was within kDangerMinDistance_m of the segment
};

/// DF of eq. (3.3) for a point-like robot at r_r moving with v_r and an obstacle at r_o.
/// Returns +Inf only for r_o == r_r (the point form is not used on the control path).
/// @rt_safe
[[nodiscard]] double danger_field_point(const Vec3& r_r, const Vec3& v_r, const Vec3& r_o,
                                        double k1) noexcept;

/// CDF_i of eq. (3.4) for the segment r_start -> r_end with tip velocities v_start, v_end
/// (position and velocity interpolated linearly in s in [0, 1]) and its gradient with respect to
/// r_o. If the distance of r_o from the segment is below kDangerMinDistance_m the obstacle is
/// moved along the normal from its closest segment point onto the tube of that radius (for an
/// obstacle exactly on the segment a fixed normal of the segment is used) and the result there
/// is returned with `clamped` set. Zero-length links and zero velocities are valid.
/// @rt_safe
[[nodiscard]] CdfSample link_cdf(const Vec3& r_start, const Vec3& v_start, const Vec3& r_end,
                                 const Vec3& v_end, const Vec3& r_o, double k1) noexcept;

/// Overload on a LinkSegment.
/// @rt_safe
[[nodiscard]] inline CdfSample link_cdf(const LinkSegment& link, const Vec3& r_o,
                                        double k1) noexcept {
  return link_cdf(link.r_start_m, link.v_start_mps, link.r_end_m, link.v_end_mps, r_o, k1);
}

/// Eq. (3.5): CDF_i(r) ∇CDF_i(r)/|∇CDF_i(r)|; zero if the gradient vanishes.
/// @rt_safe
[[nodiscard]] Vec3 repulsive_vector(const CdfSample& sample) noexcept;

/// Repulsive force of one link against a set of obstacle points.
struct LinkForce {
  Vec3 force_sum = Vec3::Zero();  ///< \vec{CDF}_{s,i}, eq. (3.6)
  Vec3 force = Vec3::Zero();      ///< \vec{CDF}^*_{s,i}, eq. (3.7); zero if force_sum is zero
  double cdf_max = 0.0;           ///< max_j CDF_i(r_j)
  int argmax = -1;                ///< index of the most dangerous obstacle, -1 if none
};

/// Eqs. (3.6)-(3.7) for one link against `obstacles`.
/// @rt_safe
void link_force(const LinkSegment& link, std::span<const Vec3> obstacles, double k1,
                LinkForce& out) noexcept;

}  // namespace tcss::control

// One-sided (unilateral) task-space limits of section 6.2.2 (eq. (6.3)), also used for the
// swivel limit of the dual-arm skill (eq. (6.9)).
//
// A coordinate x_i of one arm's task vector (eq. 5.24) has a bound x_max it must not cross
// (e.g. the bottom of a blind hole along the peg axis) and a threshold δ before it. The
// strategy of section 6.2.2, one state machine per limited coordinate:
//
//   1. while the coordinate is enforced (cs_i = 1) the limit plays no part: the controller's
//      reference is tracked and respects the bound by construction (kInactive);
//   2. while it is relaxed (cs_i = 0) evasion may move it freely as long as it stays below
//      x_max − δ (kFree);
//   3. when the threshold is crossed, a time-optimal trajectory (section 6.3) from the current
//      value and velocity to the bound at rest is planned and tracked with the equality row
//      J_i q̇_{k+1} = ẋ_lim + K e_lim of eq. (6.3) (kApproach);
//   4. at its end the coordinate is held at the bound, ẋ_lim = 0 (kHold), until cs_i = 1 again;
//      the return trajectory of chapter 5 then brings it back to the reference.
//
// tcss addition, the braking envelope: in kFree the QP also gets the inequality
// s·ẋ_i,k+1 ≤ √(2 (a/2) (s(x_max − x_i))), the task-space version of the braking bound of Fig. 6.1,
// so that the coordinate never reaches the threshold faster than the approach trajectory can
// absorb with half of δ to spare (half the deceleration, so room for tracking lag). Without it,
// evasion that crosses the threshold at speed would make the planned approach under-critical
// (Fig. 6.3): it would overshoot the bound before coming back.
//
// The bound may be an upper (x ≤ x_max) or a lower (x ≥ x_min) one; `sign` s = +1 / −1.
#pragma once

#include <cstdint>

#include "control/arm_types.hpp"
#include "control/return_trajectory.hpp"

namespace tcss::control {

struct UnilateralLimitConfig {
  int arm = 0;              ///< 0 left, 1 right
  int coordinate = 2;       ///< index into the task vector [x y z rx ry rz sw]
  double bound = 0.0;       ///< x_max (upper) or x_min (lower), in the coordinate's unit
  bool upper = true;        ///< true: x ≤ bound; false: x ≥ bound
  double threshold = 0.02;  ///< δ > 0
  double a_max = 0.5;       ///< acceleration of the approach trajectory and envelope (> 0)
  double v_max = 0.2;       ///< speed limit of the approach trajectory (> 0)
  double gain = 10.0;       ///< K of eq. (6.3), 1/s (≥ 0)
  double gain_d = 20.0;     ///< K_D of the second-order row (eq. (6.12)), 1/s (≥ 0)
  double gain_p = 100.0;    ///< K_P of the second-order row, 1/s² (≥ 0)
  [[nodiscard]] bool valid() const noexcept;
};

enum class UnilateralState : std::uint8_t { kInactive = 0, kFree, kApproach, kHold };
[[nodiscard]] const char* to_string(UnilateralState s) noexcept;

/// What the QP gets from one limit this step.
struct UnilateralRow {
  UnilateralState state = UnilateralState::kInactive;
  bool equality = false;  ///< kApproach / kHold: J_i q̇ = xd_lim + K (x_lim − x)
  double x_lim = 0.0;     ///< trajectory position at the end of the step
  double xd_lim = 0.0;    ///< trajectory velocity at the end of the step
  double xdd_lim = 0.0;   ///< trajectory acceleration over the step
  bool envelope = false;  ///< kFree: s·J_i q̇ ≤ envelope_speed
  double envelope_speed = 0.0;
};

class UnilateralLimit {
 public:
  /// False (keeping the old configuration) when invalid.
  [[nodiscard]] bool configure(const UnilateralLimitConfig& cfg) noexcept;
  [[nodiscard]] const UnilateralLimitConfig& config() const noexcept { return cfg_; }
  /// One step: `enforced` is cs_i, x and xd the coordinate's value and rate now.
  /// @rt_safe
  UnilateralRow step(bool enforced, double x, double xd, double dt_s) noexcept;
  [[nodiscard]] UnilateralState state() const noexcept { return state_; }
  void reset() noexcept { state_ = UnilateralState::kInactive; }
  /// s(bound − x): distance to the bound, negative when beyond it.
  [[nodiscard]] double margin(double x) const noexcept;

 private:
  UnilateralLimitConfig cfg_{};
  UnilateralState state_ = UnilateralState::kInactive;
  Profile profile_{};
  double t_s_ = 0.0;
};

}  // namespace tcss::control

#include "control/unilateral_limit.hpp"

#include <algorithm>
#include <cmath>

namespace tcss::control {

bool UnilateralLimitConfig::valid() const noexcept {
  return arm >= 0 && arm < kArms && coordinate >= 0 && coordinate < kTaskDim &&
         std::isfinite(bound) && std::isfinite(threshold) && threshold > 0.0 &&
         std::isfinite(a_max) && a_max > 0.0 && std::isfinite(v_max) && v_max > 0.0 &&
         std::isfinite(gain) && gain >= 0.0 && std::isfinite(gain_d) && gain_d >= 0.0 &&
         std::isfinite(gain_p) && gain_p >= 0.0;
}

const char* to_string(UnilateralState s) noexcept {
  switch (s) {
    case UnilateralState::kInactive:
      return "inactive";
    case UnilateralState::kFree:
      return "free";
    case UnilateralState::kApproach:
      return "approach";
    case UnilateralState::kHold:
      return "hold";
  }
  return "?";
}

bool UnilateralLimit::configure(const UnilateralLimitConfig& cfg) noexcept {
  if (!cfg.valid()) return false;
  cfg_ = cfg;
  state_ = UnilateralState::kInactive;
  return true;
}

double UnilateralLimit::margin(double x) const noexcept {
  return cfg_.upper ? cfg_.bound - x : x - cfg_.bound;
}

UnilateralRow UnilateralLimit::step(bool enforced, double x, double xd, double dt_s) noexcept {
  UnilateralRow row;
  if (enforced || !std::isfinite(x) || !std::isfinite(xd) || !(dt_s > 0.0)) {
    // Step 1 of section 6.2.2: the reference is tracked; the limit is idle.
    state_ = UnilateralState::kInactive;
    row.state = state_;
    return row;
  }
  if (state_ == UnilateralState::kInactive) state_ = UnilateralState::kFree;
  if (state_ == UnilateralState::kFree && margin(x) < cfg_.threshold) {
    // Step 3: the threshold is crossed; plan the time-optimal trajectory of section 6.3 to the
    // bound at rest.
    if (plan_time_optimal(x, xd, cfg_.bound, 0.0, cfg_.a_max, cfg_.v_max, profile_) ==
        PlanStatus::kOk) {
      state_ = UnilateralState::kApproach;
      t_s_ = 0.0;
    }
  }
  switch (state_) {
    case UnilateralState::kFree: {
      // tcss braking envelope s·ẋ ≤ √(2 (a/2) margin): at the threshold the coordinate needs
      // at most half of δ to stop with a_max, so the approach is over-critical (Fig. 6.3)
      // with room for the tracking lag.
      row.envelope = true;
      row.envelope_speed = std::sqrt(cfg_.a_max * std::max(0.0, margin(x)));
      break;
    }
    case UnilateralState::kApproach: {
      t_s_ += dt_s;
      double p = 0.0;
      double v = 0.0;
      double a = 0.0;
      profile_.sample(t_s_, p, v, a);
      row.equality = true;
      row.x_lim = p;
      row.xd_lim = v;
      row.xdd_lim = t_s_ >= profile_.duration_s ? 0.0 : a;
      if (t_s_ >= profile_.duration_s) state_ = UnilateralState::kHold;  // step 4
      break;
    }
    case UnilateralState::kHold:
      row.equality = true;
      row.x_lim = cfg_.bound;
      break;
    case UnilateralState::kInactive:
      break;
  }
  row.state = state_;
  return row;
}

}  // namespace tcss::control

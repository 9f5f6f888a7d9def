#include "control/nullspace_law.hpp"

#include <numbers>

namespace tcss::control {

double wrap_angle(double a) noexcept {
  if (!std::isfinite(a)) return a;
  constexpr double kTwoPi = 2.0 * std::numbers::pi;
  double r = std::fmod(a + std::numbers::pi, kTwoPi);
  if (r <= 0.0) r += kTwoPi;
  return r - std::numbers::pi;
}

bool NullSpaceLaw::configure(const TaskVec& K_diag, const DampingParams& damping) noexcept {
  if (!damping.valid() || !K_diag.allFinite() || (K_diag.array() < 0.0).any()) return false;
  K_ = K_diag;
  damping_ = damping;
  return true;
}

void NullSpaceLaw::step(const SetPointInput& in, double dt_s, SetPointOutput& out) noexcept {
  bool all_enforced = true;
  bool any_return = false;
  for (std::size_t i = 0; i < static_cast<std::size_t>(kTaskDim); ++i) {
    all_enforced = all_enforced && in.cs[i] != 0;
    any_return = any_return || (in.cs[i] != 0 && in.rs[i]);
  }
  const bool finite = std::isfinite(dt_s) && dt_s > 0.0 && in.q_k.allFinite() &&
                      in.q_ref_ic.allFinite() && in.qdot_ref_ic.allFinite() && in.x_k.allFinite() &&
                      in.x_ic.allFinite() && in.J.allFinite() && in.x_ret.allFinite() &&
                      in.xdot_ret.allFinite() && in.qdot_ev.allFinite();
  if (in.modify && !finite) {
    out.q_ref = in.q_k.allFinite() ? in.q_k : in.q_ref_ic;
    out.qdot_ref.setZero();
    out.qdot_ev_cs.setZero();
    out.law = SetPointLaw::kHold;
    out.projection = ProjectionInfo{};
    return;
  }
  if (!in.modify || (all_enforced && !any_return)) {
    // eqs. (5.6)-(5.7)
    out.q_ref = in.q_ref_ic;
    out.qdot_ref = in.qdot_ref_ic;
    out.qdot_ev_cs.setZero();
    out.law = SetPointLaw::kPassThrough;
    out.projection = ProjectionInfo{};
    out.projection.n_c = kTaskDim;
    return;
  }

  J_full_ = in.J;
  projector_.compute(J_full_, in.cs.data(), damping_);
  const auto& J_cs = projector_.J_cs();
  const Eigen::Index n_c = J_cs.rows();

  // eq. (5.5)
  out.qdot_ev_cs.noalias() = projector_.N_cs() * in.qdot_ev;

  // eq. (5.10) and the reference of the constrained coordinates; rows with rs = 1 take the
  // return trajectory (eq. 5.16 and the definition of xdot_cs below it).
  Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kTaskDim, 1> xdot_cs(n_c);
  Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kTaskDim, 1> e_cs(n_c);
  xdot_cs.noalias() = J_cs * in.qdot_ref_ic;
  int r = 0;
  for (int i = 0; i < kTaskDim; ++i) {
    const auto k = static_cast<std::size_t>(i);
    if (in.cs[k] == 0) continue;
    const bool ret = in.rs[k];
    double e = (ret ? in.x_ret[i] : in.x_ic[i]) - in.x_k[i];
    if (i >= 3) e = wrap_angle(e);
    if (ret) xdot_cs[r] = in.xdot_ret[i];
    e_cs[r] = K_[i] * e;
    ++r;
  }
  out.law = any_return ? SetPointLaw::kReturn : SetPointLaw::kEvasion;
  // eqs. (5.13) / (5.19): qdot_ref = J_cs† (xdot_cs + K e_cs) + qdot_ev,cs
  xdot_cs += e_cs;
  out.qdot_ref.noalias() = projector_.J_cs_pinv() * xdot_cs;
  out.qdot_ref += out.qdot_ev_cs;
  // eqs. (5.14) / (5.20)
  out.q_ref = in.q_k + out.qdot_ref * dt_s;
  out.projection = projector_.info();
}

}  // namespace tcss::control

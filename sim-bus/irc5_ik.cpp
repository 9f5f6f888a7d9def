#include "sim/irc5_ik.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>

#include "control/kinematics.hpp"

namespace tcss::sim {

namespace c = control;

const char* ik_status_name(IkStatus s) noexcept {
  switch (s) {
    case IkStatus::kOk:
      return "ok";
    case IkStatus::kNotConverged:
      return "no solution within the joint limits";
    case IkStatus::kNonFinite:
      return "non-finite input";
  }
  return "?";
}

double wrap_angle(double a) noexcept {
  constexpr double kPi = 3.14159265358979323846;
  a = std::fmod(a + kPi, 2.0 * kPi);
  if (a <= 0.0) a += 2.0 * kPi;
  return a - kPi;
}

namespace {
// Damped least squares: dq = J^T (J J^T + lambda^2 I)^-1 e. The swivel row is weighted down
// (radians of arm angle matter less than millimetres at the TCP while converging).
c::JointVec dls_step(const c::TaskJacobian& J_task, Eigen::Matrix<double, 7, 1> e, double damping,
                     Eigen::LDLT<Eigen::Matrix<double, 7, 7>>& ldlt) noexcept {
  c::TaskJacobian J = J_task;
  constexpr double kSwivelWeight = 0.3;
  J.row(6) *= kSwivelWeight;
  e(6) *= kSwivelWeight;
  Eigen::Matrix<double, 7, 7> A = J * J.transpose();
  A.diagonal().array() += damping * damping;
  ldlt.compute(A);
  return J.transpose() * ldlt.solve(e);
}
}  // namespace

bool tcp_pose(const c::ArmModel& arm, const c::JointVec& q, IkGoal& pose) noexcept {
  c::ArmKinematics k;
  const c::KinematicsStatus st = c::compute_arm_kinematics(arm, q, c::JointVec::Zero(), k);
  if (st == c::KinematicsStatus::kNonFiniteInput) return false;
  pose.T_world_tcp = k.T_world_tcp;
  pose.swivel_rad = k.x_task(6);
  return true;
}

IkResult solve_ik(const c::ArmModel& arm, const IkGoal& goal, const c::JointVec& seed,
                  const IkOptions& opt, c::JointVec& q_out) noexcept {
  IkResult r;
  q_out = seed;
  if (!seed.allFinite() || !goal.T_world_tcp.matrix().allFinite() ||
      !std::isfinite(goal.swivel_rad)) {
    r.status = IkStatus::kNonFinite;
    return r;
  }
  c::JointVec lo;
  c::JointVec hi;
  for (int j = 0; j < c::kJoints; ++j) {
    lo(j) = arm.joints[j].limits.q_min_rad + opt.limit_margin_rad;
    hi(j) = arm.joints[j].limits.q_max_rad - opt.limit_margin_rad;
  }
  c::JointVec q = seed.cwiseMax(lo).cwiseMin(hi);
  const Eigen::Vector3d p_goal = goal.T_world_tcp.translation();
  const Eigen::Matrix3d R_goal = goal.T_world_tcp.linear();
  const int n_iter = std::clamp(opt.max_iterations, 1, kMaxIkIterations);
  c::ArmKinematics k;
  Eigen::LDLT<Eigen::Matrix<double, 7, 7>> ldlt;
  // With a free swivel: centre the joints until the TCP is near the goal, then hold the
  // swivel reached and converge on all seven rows.
  bool free_swivel = opt.free_swivel;
  double swivel_goal = goal.swivel_rad;
  double last_null_step = 1.0;
  for (int it = 0; it <= n_iter; ++it) {
    (void)c::compute_arm_kinematics(arm, q, c::JointVec::Zero(), k);
    Eigen::Matrix<double, 7, 1> e;
    e.head<3>() = p_goal - k.T_world_tcp.translation();
    e.segment<3>(3) = c::orientation_error(R_goal, k.T_world_tcp.linear());
    if (free_swivel &&
        ((e.head<3>().norm() < 1e-4 && e.segment<3>(3).norm() < 1e-3 && last_null_step < 1e-4) ||
         it >= n_iter / 2)) {
      free_swivel = false;
      swivel_goal = k.x_task(6);
    }
    e(6) = wrap_angle(swivel_goal - k.x_task(6));
    r.pos_err_m = e.head<3>().norm();
    r.rot_err_rad = e.segment<3>(3).norm();
    r.swivel_err_rad = free_swivel ? 0.0 : std::abs(e(6));
    r.iterations = it;
    if (!free_swivel && r.pos_err_m <= opt.pos_tol_m && r.rot_err_rad <= opt.rot_tol_rad &&
        r.swivel_err_rad <= opt.swivel_tol_rad) {
      r.status = IkStatus::kOk;
      q_out = q;
      return r;
    }
    if (it == n_iter) break;
    c::JointVec dq;
    if (free_swivel) {
      // dq = J6^+ e6 + (I - J6^+ J6) k (q_mid - q), J6^+ the damped pseudo-inverse.
      const Eigen::Matrix<double, 6, 7> J6 = k.J_task.topRows<6>();
      Eigen::Matrix<double, 6, 6> A6 = J6 * J6.transpose();
      A6.diagonal().array() += opt.damping * opt.damping;
      const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> l6(A6);
      const Eigen::Matrix<double, 7, 6> Jp =
          J6.transpose() * l6.solve(Eigen::Matrix<double, 6, 6>::Identity());
      const c::JointVec z = opt.centering_gain * (0.5 * (lo + hi) - q);
      const c::JointVec dz = z - Jp * (J6 * z);
      last_null_step = dz.cwiseAbs().maxCoeff();
      dq = Jp * e.head<6>() + dz;
    } else {
      dq = dls_step(k.J_task, e, opt.damping, ldlt);
    }
    const double m = dq.cwiseAbs().maxCoeff();
    if (!(m < 1e9)) break;
    if (m > opt.max_step_rad) dq *= opt.max_step_rad / m;
    q = (q + dq).cwiseMax(lo).cwiseMin(hi);
  }
  q_out = q;
  r.status = IkStatus::kNotConverged;
  return r;
}

}  // namespace tcss::sim

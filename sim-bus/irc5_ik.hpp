// Inverse kinematics of one 7-DoF arm for the emulated IRC5's motion planner: damped least
// squares on the 7×7 task Jacobian [v; omega; d(sw)/dt] of eq. (5.24), so a TCP pose plus a
// swivel angle (eq. 2.1) fixes all seven joints. Joint limits are respected by clamping each
// step. Allocation-free and bounded (kMaxIkIterations); used at the start of a move, never per
// 4 ms tick.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>

#include "control/arm_types.hpp"
#include "control/robot_model.hpp"

namespace tcss::sim {

enum class IkStatus : std::uint8_t {
  kOk = 0,
  kNotConverged,  ///< the iteration limit was reached (target out of reach or at a limit)
  kNonFinite,     ///< NaN or Inf in the seed or the target
};
[[nodiscard]] const char* ik_status_name(IkStatus s) noexcept;

struct IkOptions {
  int max_iterations = 200;
  double pos_tol_m = 1e-6;    ///< |p_target - p| at convergence
  double rot_tol_rad = 1e-5;  ///< |log(R_target R^T)| at convergence
  double swivel_tol_rad = 1e-4;
  double damping = 1e-3;      ///< lambda of (J J^T + lambda^2 I)
  double max_step_rad = 0.2;  ///< largest joint change per iteration
  /// Joint limits shrunk by this margin, so a solution is strictly inside them.
  double limit_margin_rad = 1e-3;
  /// Leave the swivel angle free (goal.swivel_rad ignored): the seventh degree of freedom
  /// then moves the joints towards the middle of their ranges, in the null space of the TCP
  /// rows. For MoveJ, whose path is in joint space anyway.
  bool free_swivel = false;
  double centering_gain = 0.05;  ///< fraction of (q_mid - q) per iteration when free_swivel
};

inline constexpr int kMaxIkIterations = 1000;

/// Pose goal: TCP in the world frame and the swivel angle of eq. (2.1).
struct IkGoal {
  Eigen::Isometry3d T_world_tcp = Eigen::Isometry3d::Identity();
  double swivel_rad = 0.0;
};

struct IkResult {
  IkStatus status = IkStatus::kNotConverged;
  int iterations = 0;
  double pos_err_m = 0.0;
  double rot_err_rad = 0.0;
  double swivel_err_rad = 0.0;
};

/// Solves for q from `seed`; `q_out` holds the last iterate either way (inside the limits).
/// @rt_safe (bounded by opt.max_iterations <= kMaxIkIterations)
[[nodiscard]] IkResult solve_ik(const control::ArmModel& arm, const IkGoal& goal,
                                const control::JointVec& seed, const IkOptions& opt,
                                control::JointVec& q_out) noexcept;

/// TCP pose and swivel at q (forward kinematics, eq. 2.1).
/// @rt_safe
[[nodiscard]] bool tcp_pose(const control::ArmModel& arm, const control::JointVec& q,
                            IkGoal& pose) noexcept;

/// Wraps an angle difference into (-pi, pi].
[[nodiscard]] double wrap_angle(double a) noexcept;

}  // namespace tcss::sim

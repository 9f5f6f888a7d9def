// Kinematics of the two 7-DoF arms (docs/robot-model.md): forward kinematics in the world
// frame, link segments with tip velocities and linear-velocity Jacobians (eq. 3.9), the 6×7
// geometric TCP Jacobian, XYZ Euler angles, the swivel angle of eq. (2.1) and its Jacobian
// row, the 7×7 task Jacobian over v = [vx vy vz wx wy wz sw] (eq. 5.24) and the relative
// Jacobian of eq. (6.7). Everything is fixed-size; nothing allocates.
//
// Conventions (see docs/robot-model.md):
//  - All vectors are in the world frame. Joint i's frame is the URDF one: parent frame, fixed
//    origin, then a rotation of q_i about the joint axis.
//  - Link i runs from the origin of joint i's frame (start tip) to the origin of joint i+1's
//    frame (end tip); link 7 ends at the TCP.
//  - x_task = [x y z  phi theta psi  sw]: TCP position, XYZ Euler angles with
//    R = Rx(phi) Ry(theta) Rz(psi) (rotations about the moving axes), swivel angle.
//  - J_task rows 0..2 are the TCP linear velocity, rows 3..5 the TCP angular velocity omega in
//    the world frame (geometric rows, as v of eq. 5.24 and as eq. 6.7 needs), row 6 is
//    d(sw)/dt. Rows 3..5 are NOT the Euler-angle rates: d/dt [phi theta psi] =
//    T(phi, theta)^-1 omega, see euler_xyz_rate_matrix() and analytic_task_jacobian().
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>

#include "control/arm_types.hpp"
#include "control/robot_model.hpp"

namespace tcss::control {

/// 6×14 relative Jacobian of eq. (6.7) over [qdot_L; qdot_R].
using RelativeJacobian = Eigen::Matrix<double, kTcpDim, 2 * kJoints>;
/// One row over the 7 joints of an arm (the swivel row).
using JointRow = Eigen::Matrix<double, 1, kJoints>;

enum class KinematicsStatus : std::uint8_t {
  kOk = 0,
  /// The swivel angle is undefined here (elbow on the shoulder-wrist line, the shoulder-wrist
  /// line parallel to z, or wrist on the shoulder): sw is still finite (eq. 2.1 with
  /// atan2(0, 0) = 0), the swivel row of J_task is set to zero. Everything else is valid.
  kSwivelDegenerate,
  /// q or qdot holds NaN or Inf: the output was not touched.
  kNonFiniteInput,
};

/// Below this "radius" (sqrt(a^2 + b^2) of eq. 2.1's atan2 arguments, in metres) the swivel
/// angle counts as degenerate.
inline constexpr double kSwivelDegenerateRadiusMetres = 1e-6;

/// What compute_arm_kinematics fills.
enum class KinematicsParts : std::uint8_t {
  kAll,  ///< everything in ArmKinematics
  /// The TCP and task quantities only (T_world_tcp, x_task, J_task, J_tcp and the swivel
  /// points), bit for bit as kAll computes them; `links` is left unchanged. For poses whose
  /// link segments nobody reads (a reference pose).
  kTask,
  /// The link segments' ends and radii, the TCP pose and the swivel points only (what the
  /// known-obstacle filter and a pose check read), bit for bit as kAll; the Jacobians, tip
  /// velocities and task coordinates are left unchanged, and the swivel angle is not checked
  /// (the status is kOk or kNonFiniteInput).
  kGeometry,
};

/// @rt_safe Copies what KinematicsParts::kTask fills (T_world_tcp, x_task, J_task, J_tcp, the
/// swivel points) from `from` to `to`; the rest of `to` is left unchanged, as kTask leaves it.
void copy_task_part(const ArmKinematics& from, ArmKinematics& to) noexcept;

/// Forward kinematics, link segments, tip velocities, all Jacobians of one arm (world frame).
/// On kNonFiniteInput `out` is left unchanged. `T_world_link`, when given, also receives the
/// link frames of compute_link_frames (the same values, from the same pass).
/// @rt_safe
[[nodiscard]] KinematicsStatus compute_arm_kinematics(
    const ArmModel& arm, const JointVec& q_rad, const JointVec& qdot_radps, ArmKinematics& out,
    KinematicsParts parts = KinematicsParts::kAll,
    std::array<Eigen::Isometry3d, kLinks>* T_world_link = nullptr) noexcept;

/// J̇_task, the time derivative of J_task along the joint velocity `k` was computed with (`k`
/// from KinematicsParts::kAll with qdot_radps), in closed form: column j of a point's Jacobian,
/// z_j × (r_p − r_j), changes at (ω_j × z_j) × (r_p − r_j) + z_j × (v_p − v_j), with
/// ω_j = Σ_{i<j} q̇_i z_i the angular velocity of the link that carries axis j; the angular
/// rows z_j at ω_j × z_j; the swivel row by differentiating eq. (2.1)'s row through its
/// atan2 arguments. J̇_task q̇ is the task acceleration at q̈ = 0 (the J̇q̇ of eqs. 6.11–6.12).
/// The swivel row is zero where the swivel is degenerate (as J_task's).
/// @rt_safe
void task_jacobian_rate(const ArmModel& arm, const ArmKinematics& k, const JointVec& qdot_radps,
                        TaskJacobian& Jdot) noexcept;

/// Both arms (index = Arm). Returns one status per arm.
/// @rt_safe
[[nodiscard]] std::array<KinematicsStatus, kArms> compute_robot_kinematics(
    const RobotModel& model, const std::array<JointVec, kArms>& q_rad,
    const std::array<JointVec, kArms>& qdot_radps, std::array<ArmKinematics, kArms>& out) noexcept;

/// World frames of the 7 links: link i's frame is joint i's frame after its rotation q_i (the
/// URDF child link frame). For placing points fixed to a link (sensor spots, eq. 5.22).
/// @rt_safe
[[nodiscard]] KinematicsStatus compute_link_frames(
    const ArmModel& arm, const JointVec& q_rad,
    std::array<Eigen::Isometry3d, kLinks>& T_world_link) noexcept;

/// Linear-velocity Jacobian of a point rigidly attached to link `link` (0-based), at r_world_m
/// now: column j = z_j x (r - r_j) for j <= link, zero after. Uses the joint axes and origins
/// held in `k` (J_tcp's angular rows and the link start tips). For a point on the segment,
/// r = (1 - s) r_start + s r_end, this equals (1 - s) J_start + s J_end.
/// @rt_safe
void point_jacobian(const ArmKinematics& k, int link, const Vec3& r_world_m,
                    PointJacobian& J) noexcept;

/// Swivel angle of eq. (2.1) from shoulder O, elbow E, wrist W and the base z axis.
struct SwivelAngle {
  double sw_rad = 0.0;    ///< in (-pi/2, 3pi/2]
  double radius_m = 0.0;  ///< sqrt(a^2 + b^2) of the atan2 arguments (0: undefined)
  bool degenerate = false;
};

/// eq. (2.1): sw = atan2(w . (z x p), -z . p) + pi/2, e = E - O, w = (W - O)/|W - O|,
/// p = (I - w w^T) e.
/// @rt_safe
[[nodiscard]] SwivelAngle swivel_angle(const Vec3& r_shoulder_m, const Vec3& r_elbow_m,
                                       const Vec3& r_wrist_m, const Vec3& z_axis) noexcept;

/// Analytic Jacobian row of eq. (2.1): d(sw)/dt = row * qdot, given the linear-velocity
/// Jacobians of O, E and W. Zero row when degenerate (see SwivelAngle::degenerate).
/// @rt_safe
[[nodiscard]] SwivelAngle swivel_jacobian(const Vec3& r_shoulder_m, const Vec3& r_elbow_m,
                                          const Vec3& r_wrist_m, const Vec3& z_axis,
                                          const PointJacobian& J_shoulder,
                                          const PointJacobian& J_elbow,
                                          const PointJacobian& J_wrist, JointRow& row) noexcept;

/// XYZ Euler angles [phi theta psi] with R = Rx(phi) Ry(theta) Rz(psi); theta in
/// [-pi/2, pi/2], phi and psi in (-pi, pi]. At theta = +-pi/2 (gimbal lock) psi = 0.
/// @rt_safe
[[nodiscard]] Vec3 euler_xyz_from_rotation(const Mat3& R) noexcept;

/// R = Rx(phi) Ry(theta) Rz(psi).
/// @rt_safe
[[nodiscard]] Mat3 rotation_from_euler_xyz(const Vec3& euler_rad) noexcept;

/// T(phi, theta) with omega_world = T * d/dt[phi theta psi] for R = Rx(phi) Ry(theta) Rz(psi).
/// Singular at cos(theta) = 0.
/// @rt_safe
[[nodiscard]] Mat3 euler_xyz_rate_matrix(const Vec3& euler_rad) noexcept;

/// The task Jacobian with Euler-rate rows: rows 3..5 = T^-1 * J_task rows 3..5, so that
/// d/dt x_task = J_A * qdot exactly. Returns false (J_A untouched) when |cos(theta)| < 1e-6.
/// @rt_safe
[[nodiscard]] bool analytic_task_jacobian(const ArmKinematics& arm, TaskJacobian& J_A) noexcept;

/// Orientation error as a rotation vector in the world frame, log(R_ref R^T): the angular
/// velocity omega = K e turns R towards R_ref. Pairs with the geometric rows 3..5 of J_task
/// in the closed-loop laws (5.13), (5.19).
/// @rt_safe
[[nodiscard]] Vec3 orientation_error(const Mat3& R_ref, const Mat3& R) noexcept;

/// Pose of the right TCP in the left TCP frame: p_rel = R_L^T (p_R - p_L), R_rel = R_L^T R_R.
/// @rt_safe
[[nodiscard]] Eigen::Isometry3d relative_pose(const ArmKinematics& left,
                                              const ArmKinematics& right) noexcept;

/// eq. (6.7): J_rel over [qdot_L; qdot_R] so that J_rel qdot = [dp_rel/dt; omega_rel], both
/// in the left TCP frame, with omega_rel = R_L^T (omega_R - omega_L):
///   J_rel = [R_L^T 0; 0 R_L^T] [-J_L  J_R] + [0 S(p_rel) R_L^T; 0 0] [J_L 0]
/// with J_L, J_R the 6×7 geometric TCP Jacobians (the swivel row plays no part).
/// @rt_safe
void relative_jacobian(const ArmKinematics& left, const ArmKinematics& right,
                       RelativeJacobian& J_rel) noexcept;

/// J̇_rel q̇ of eq. (6.12), the relative acceleration at q̈ = 0, in the left TCP frame, from
/// both arms' kinematics (kAll, computed with qd_L and qd_R) and their J̇_task
/// (task_jacobian_rate): with a, α the TCP accelerations J̇q̇ and v, ω the TCP velocities,
///   d/dt ṗ_rel = R_Lᵀ(Δa − ω_L × Δv) + ṗ_rel × (R_Lᵀω_L) + p_rel × (R_Lᵀα_L),
///   d/dt ω_rel = R_Lᵀ(Δα − ω_L × Δω),
/// Δ = right − left, ṗ_rel = R_LᵀΔv + p_rel × (R_Lᵀω_L) (the rows of eq. 6.7).
/// @rt_safe
[[nodiscard]] Eigen::Matrix<double, kTcpDim, 1> relative_jacobian_rate_qdot(
    const ArmKinematics& left, const ArmKinematics& right, const JointVec& qd_left,
    const JointVec& qd_right, const TaskJacobian& Jdot_left,
    const TaskJacobian& Jdot_right) noexcept;

/// Skew-symmetric S(v) with S(v) u = v x u.
/// @rt_safe
[[nodiscard]] Mat3 skew(const Vec3& v) noexcept;

}  // namespace tcss::control

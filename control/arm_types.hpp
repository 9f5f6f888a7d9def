// Shared fixed-size types of the control library: one 7-DoF arm, its link segments and task
// Jacobian. Everything here is statically sized; nothing allocates.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>

namespace tcss::control {

inline constexpr int kArms = 2;     ///< left = 0, right = 1
inline constexpr int kJoints = 7;   ///< revolute joints per arm
inline constexpr int kLinks = 7;    ///< link segments per arm (joint i frame to joint i+1 / TCP)
inline constexpr int kTaskDim = 7;  ///< task coordinates [x y z rx ry rz swivel] (eq. 5.24)
inline constexpr int kTcpDim = 6;   ///< TCP coordinates without the swivel

enum class Arm : std::uint8_t { kLeft = 0, kRight = 1 };

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using JointVec = Eigen::Matrix<double, kJoints, 1>;
using TaskVec = Eigen::Matrix<double, kTaskDim, 1>;
/// 7×7 task Jacobian over v = [vx vy vz wx wy wz sw] (eq. 5.24).
using TaskJacobian = Eigen::Matrix<double, kTaskDim, kJoints>;
/// 6×7 geometric Jacobian of the TCP (linear rows first).
using GeometricJacobian = Eigen::Matrix<double, kTcpDim, kJoints>;
/// 3×7 linear-velocity Jacobian of a point on the arm.
using PointJacobian = Eigen::Matrix<double, 3, kJoints>;

/// One link of the capsule model, from the thesis's first tip (start) to its second (end),
/// in the world frame, with the linear velocities of both tips and their Jacobians (eq. 3.9
/// applies the repulsive force at both tips).
struct LinkSegment {
  Vec3 r_start_m = Vec3::Zero();
  Vec3 r_end_m = Vec3::Zero();
  Vec3 v_start_mps = Vec3::Zero();
  Vec3 v_end_mps = Vec3::Zero();
  PointJacobian J_start = PointJacobian::Zero();
  PointJacobian J_end = PointJacobian::Zero();
  double radius_m = 0.0;  ///< capsule radius
};

/// Everything the control step needs about one arm at one instant, filled by the kinematics.
struct ArmKinematics {
  std::array<LinkSegment, kLinks> links{};
  Eigen::Isometry3d T_world_tcp = Eigen::Isometry3d::Identity();
  /// [x y z] of the TCP, its XYZ Euler angles (thesis convention), swivel angle (eq. 2.1).
  TaskVec x_task = TaskVec::Zero();
  TaskJacobian J_task = TaskJacobian::Zero();
  GeometricJacobian J_tcp = GeometricJacobian::Zero();
  Vec3 r_shoulder_m = Vec3::Zero();
  Vec3 r_elbow_m = Vec3::Zero();
  Vec3 r_wrist_m = Vec3::Zero();
};

}  // namespace tcss::control

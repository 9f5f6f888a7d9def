// Robot model of the dual-arm robot: two 7-DoF revolute chains described the URDF way (fixed
// joint origin xyz + rpy, then a rotation about the joint axis), with joint limits, capsule
// radii and the tool centre point. Loaded once at init from TOML (docs/robot-model.md);
// read-only afterwards, so the kinematics may use it from the 4 ms cycle.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <string>
#include <string_view>

#include "control/arm_types.hpp"

namespace tcss::control {

/// Limits of one joint. Velocity and acceleration limits are symmetric: |qdot| <= qdot_max.
struct JointLimits {
  double q_min_rad = 0.0;
  double q_max_rad = 0.0;
  double qdot_max_radps = 0.0;
  double qddot_max_radps2 = 0.0;
};

/// One revolute joint. Its frame is T_parent_joint (the URDF <origin>) followed by a rotation
/// of q about `axis` (unit, in the joint frame). The parent is the previous joint's frame, or
/// the arm base for the first joint.
struct JointModel {
  std::string name;
  Eigen::Isometry3d T_parent_joint = Eigen::Isometry3d::Identity();
  Vec3 axis = Vec3::UnitZ();
  JointLimits limits{};
};

/// Joints whose frame origins give the shoulder O, elbow E and wrist W points of eq. (2.1).
/// Zero-based chain positions (the TOML file uses one-based ones).
struct SwivelPoints {
  int shoulder = 1;
  int elbow = 3;
  int wrist = 5;
};

/// One 7-DoF arm. Link i (0-based) runs from the origin of joint i's frame to the origin of
/// joint i+1's frame; the last link runs from joint 7's origin to the TCP.
/// One infrared distance spot of the sensor shells (thesis, section 5.3.2): fixed to a link,
/// its beam along its own z axis (eq. 5.22), wired as spot `index` of sensor board `board`.
struct SpotModel {
  int link = 0;   ///< 0-based link index (link i runs from joint i's frame to joint i+1's)
  int board = 0;  ///< sensor board number on the sensor bus (0..31)
  int index = 0;  ///< spot number on that board (0..15)
  /// T_k^{DH,i} of eq. (5.23): from the frame of joint `link` (after its rotation) to the spot.
  Eigen::Isometry3d T_link_spot = Eigen::Isometry3d::Identity();
};

inline constexpr int kMaxSpotsPerArm = 64;

struct ArmModel {
  std::string name;  ///< "left" or "right"
  Eigen::Isometry3d T_world_base = Eigen::Isometry3d::Identity();
  std::array<JointModel, kJoints> joints{};
  /// From the last joint's frame (after its rotation) to the tool centre point.
  Eigen::Isometry3d T_last_tcp = Eigen::Isometry3d::Identity();
  std::array<double, kLinks> link_radius_m{};
  SwivelPoints swivel{};
  std::array<SpotModel, kMaxSpotsPerArm> spots{};
  int spot_count = 0;
};

/// The whole robot: arms indexed by Arm (left = 0, right = 1).
struct RobotModel {
  std::string name;
  std::array<ArmModel, kArms> arms{};

  [[nodiscard]] const ArmModel& arm(Arm a) const noexcept {
    return arms[static_cast<std::size_t>(a)];
  }
};

enum class ModelLoadStatus : std::uint8_t {
  kOk = 0,
  kFileUnreadable,  ///< the file could not be opened or read
  kSyntaxError,     ///< not valid TOML
  kInvalid,         ///< valid TOML, but not a valid robot model
};

/// Outcome of loading a robot model. When not ok, `message()` is "file:line:col: sentence".
struct ModelLoadResult {
  ModelLoadStatus status = ModelLoadStatus::kOk;
  std::string file;
  std::uint32_t line = 0;    ///< 1-based; 0 when unknown
  std::uint32_t column = 0;  ///< 1-based; 0 when unknown
  std::string sentence;

  [[nodiscard]] bool ok() const noexcept { return status == ModelLoadStatus::kOk; }
  /// "file:line:col: sentence" (line and col left out when unknown).
  [[nodiscard]] std::string message() const;
};

/// Load a robot model from a TOML file. Never throws; on failure `out` is left unchanged.
[[nodiscard]] ModelLoadResult load_robot_model_file(const std::string& path, RobotModel& out);

/// Load a robot model from TOML text; `source_name` stands for the file name in messages.
[[nodiscard]] ModelLoadResult load_robot_model_string(std::string_view toml_text,
                                                      const std::string& source_name,
                                                      RobotModel& out);

/// Path of the default model (ABB YuMi / IRB 14000) relative to the source tree.
inline constexpr const char* kDefaultRobotModelPath = "config/robot/yumi.toml";

/// URDF rpy: R = Rz(yaw) * Ry(pitch) * Rx(roll), rpy = [roll, pitch, yaw].
[[nodiscard]] Mat3 rotation_from_rpy(const Vec3& rpy_rad) noexcept;

}  // namespace tcss::control

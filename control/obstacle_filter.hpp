// Known-obstacle filtering (thesis, section 5.3.2): a reconstructed obstacle point that lies on
// (within a tolerance of) the robot's own geometry or a known fixture of the work cell is
// explained by it and discarded; only unexplained points reach the danger field.
//
// Geometry: both arms as capsules (ArmKinematics link segments and radii), fixtures as
// oriented boxes. The convex queries use libccd's GJK on support functions: a point is
// explained when the sphere of radius `tolerance_m` around it intersects a known body. No
// allocation; bounded (at most kMaxFixtures + 2·kLinks GJK calls per point, each with a fixed
// iteration bound).
#pragma once

#include <array>
#include <cstdint>

#include "control/arm_types.hpp"

namespace tcss::control {

inline constexpr int kMaxFixtures = 32;
/// Default tolerance: three standard deviations of the Sharp spot's noise at 80 cm
/// (σ = 2 mm + 1 % of 800 mm = 10 mm) → 3 cm.
inline constexpr double kDefaultFilterToleranceM = 0.03;

struct FixtureBox {
  Eigen::Isometry3d T_world_box = Eigen::Isometry3d::Identity();
  Vec3 half_extents_m = Vec3::Zero();
};

struct WorkCell {
  std::array<FixtureBox, kMaxFixtures> boxes{};
  int box_count = 0;
};

/// Why a point was discarded (or not).
enum class PointVerdict : std::uint8_t {
  kUnknownObstacle,  ///< not explained: keep it, it may be a person
  kOwnArm,           ///< explained by an arm's own capsule
  kFixture,          ///< explained by a work-cell box
};

/// @rt_safe Classifies one reconstructed point against both arms and the work cell.
[[nodiscard]] PointVerdict classify_point(const Vec3& r_o_m,
                                          const std::array<ArmKinematics, kArms>& arms,
                                          const WorkCell& cell, double tolerance_m) noexcept;

/// @rt_safe Classifies a "too close" reading (thesis, section 5.1: under the Sharp's minimum
/// range its output is ambiguous): the obstacle lies somewhere on the beam between the spot at
/// `spot_m` and `end_m` (the minimum range along the beam). The reading is explained when that
/// segment, widened by `tolerance_m`, meets a known body that the beam heads into: the beam is
/// blocked there by the other arm, another link or a fixture. Bodies of the spot's own arm
/// (`spot_arm`) that contain the spot (the shell it is mounted on, a neighbour's capsule at a
/// joint) cannot block its beam and are not considered, as the simulated boards do. A body of
/// the other arm or a fixture that contains the spot, or comes within 1 cm of it (the pose's
/// uncertainty), covers it and explains the reading whichever way the beam looks.
[[nodiscard]] PointVerdict classify_beam(const Vec3& spot_m, const Vec3& end_m, int spot_arm,
                                         const std::array<ArmKinematics, kArms>& arms,
                                         const WorkCell& cell, double tolerance_m) noexcept;

}  // namespace tcss::control

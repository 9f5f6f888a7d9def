// The work cell (docs/work-cell.md): where the robot stands and what else is fixed in the cell
// (tables, boxes), and the tolerance of the known-obstacle filter (thesis, section 5.3.2).
// Loaded once at init from TOML; the firmware's filter and the simulated world read the same
// file, so a fixture the boards see is a fixture the filter explains.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <string>
#include <string_view>

#include "control/obstacle_filter.hpp"
#include "control/robot_model.hpp"

namespace tcss::control {

struct WorkCellConfig {
  std::string name;
  /// T_w^R of eq. (5.23): the robot's frame in the cell's world frame. The robot model gives
  /// each arm's base in the robot frame; apply_robot_base() composes the two.
  Eigen::Isometry3d T_world_robot = Eigen::Isometry3d::Identity();
  double filter_tolerance_m = kDefaultFilterToleranceM;
  WorkCell cell{};  ///< every fixture (tables included) as an oriented box
  std::array<std::string, kMaxFixtures> fixture_names{};
};

/// Load a work cell from TOML. Never throws; on failure `out` is unchanged and message() is
/// "file:line:col: sentence".
[[nodiscard]] ModelLoadResult load_work_cell_file(const std::string& path, WorkCellConfig& out);
[[nodiscard]] ModelLoadResult load_work_cell_string(std::string_view toml_text,
                                                    const std::string& source_name,
                                                    WorkCellConfig& out);

/// Places the robot in the cell: every arm's T_world_base becomes T_world_robot · T_robot_base.
void apply_robot_base(const Eigen::Isometry3d& T_world_robot, RobotModel& model) noexcept;

/// Path of the default cell relative to the source tree.
inline constexpr const char* kDefaultWorkCellPath = "config/cell/default.toml";

}  // namespace tcss::control

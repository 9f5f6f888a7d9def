// People in the simulated cell (docs/people.md): capsule skeletons (legs, torso, head, arms)
// moving along a scripted path of timed waypoints (linear interpolation, standing still
// before the first and after the last) or with a constant velocity, and optionally leaving
// along a second path once the simulation reports an event (a suspension of the skill).
// Loaded at init from TOML; world_at() and trigger() are @rt_safe (no allocation) so a stepping
// loop can call them every tick.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "control/robot_model.hpp"
#include "control/work_cell.hpp"
#include "sim/simulated_boards.hpp"

namespace tcss::sim {

struct Waypoint {
  double t_s = 0.0;
  Eigen::Vector2d xy_m = Eigen::Vector2d::Zero();
};

/// An event of the simulated run that can send a person away (`leave_on`).
enum class LeaveTrigger : std::uint8_t {
  kNone = 0,
  kSuspension = 1,  ///< the emulated controller stopped the arms' path (a suspended skill)
};

struct PersonScript {
  std::string name;
  double height_m = 1.75;
  bool fixed_yaw = false;  ///< false: the person faces the way they walk
  double yaw_rad = 0.0;
  std::vector<Waypoint> path;  ///< timed waypoints, or one start point for constant velocity
  bool constant_velocity = false;
  Eigen::Vector2d velocity_mps = Eigen::Vector2d::Zero();
  /// The person follows `path` until `leave_on` happens, then walks `leave_path` from where
  /// they stand: waypoint times relative to the event, strictly increasing, the first > 0.
  LeaveTrigger leave_on = LeaveTrigger::kNone;
  std::vector<Waypoint> leave_path;
  double left_at_s = -1.0;  ///< run state: when the trigger happened (-1: not yet)

  /// @rt_safe Where the feet are at time t_s, and the heading.
  void place(double t_s, Eigen::Vector2d& xy_m, double& heading_rad) const noexcept;
  /// @rt_safe As place(), ignoring the trigger (the scripted path alone).
  void place_unlocked(double t_s, Eigen::Vector2d& xy_m, double& heading_rad) const noexcept;
  /// @rt_safe The skeleton at time t_s.
  [[nodiscard]] PersonPose at(double t_s) const noexcept;
};

struct PeopleScript {
  std::vector<PersonScript> people;
  /// @rt_safe Sets world.people and world.person_count for time t_s (boxes untouched).
  void world_at(double t_s, WorldState& world) const noexcept;
  /// @rt_safe Event `what` happened at t_s: every person waiting for it starts leaving (once).
  /// Returns how many did.
  int trigger(LeaveTrigger what, double t_s) noexcept;
};

/// A standing person with feet at `feet`, facing `yaw_rad` (0: facing +x).
[[nodiscard]] PersonPose person_at(const Vec3& feet, double yaw_rad, double height_m) noexcept;

/// Loaders; message() is "file:line:col: sentence" on failure, `out` unchanged.
[[nodiscard]] control::ModelLoadResult load_people_file(const std::string& path, PeopleScript& out);
[[nodiscard]] control::ModelLoadResult load_people_string(std::string_view text,
                                                          const std::string& source_name,
                                                          PeopleScript& out);

/// The [[person]] tables of a larger TOML document whose other keys belong to the caller (a
/// scenario file, docs/scenarios.md); same rules and messages as a people file.
[[nodiscard]] control::ModelLoadResult load_people_section(std::string_view text,
                                                           const std::string& source_name,
                                                           PeopleScript& out);

/// The work cell's fixtures as world boxes (the same boxes the firmware's filter knows).
void add_cell_fixtures(const control::WorkCellConfig& cell, WorldState& world) noexcept;

}  // namespace tcss::sim

// Scenario files (docs/scenarios.md): one closed-loop run described in TOML — the robot, the
// work cell, the task programs of the emulated IRC5, the firmware's control law, the people
// walking through the cell and the faults to inject. Loaded once at init; paths in the file are
// relative to the file's own directory.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "control/robot_model.hpp"
#include "firmware/control_tuning.hpp"
#include "firmware/skill_limits.hpp"
#include "sim/people.hpp"

namespace tcss::scenario {

/// The firmware's reaction to danger: the QP law of chapter 6, the null-space law of chapter 5,
/// no reaction at all (set points forwarded, a baseline) or suspension only (a baseline).
enum class ScenarioLaw : std::uint8_t { kQp, kNullSpace, kOff, kStopOnly };
[[nodiscard]] const char* to_string(ScenarioLaw law) noexcept;

/// Where a scenario runs by default (tcss-scenario --mode overrides it): in memory, in lockstep
/// virtual time (tests use this); or in real time, the firmware as its own process, on the sim
/// transport, on SocketCAN interfaces, or on SocketCAN when vcan0..vcan2 exist, else sim.
enum class ScenarioBus : std::uint8_t { kMemory, kSim, kSocketCan, kAuto };
[[nodiscard]] const char* to_string(ScenarioBus bus) noexcept;

/// A sensor board that sends nothing (no readings, no status) from from_s to to_s.
struct BoardFault {
  int board = 0;
  double from_s = 0.0;
  double to_s = 0.0;
};

/// Frames of the world lost on their way to the firmware (a flaky bus): on bus `bus`, from
/// from_s to to_s, every `every`-th frame the world sends (1: all of them), only those with CAN
/// ID `id` when id >= 0.
struct FrameDropFault {
  int bus = 0;  ///< drivers::BusId: 0 sensor, 1 controller, 2 axes
  double from_s = 0.0;
  double to_s = 0.0;
  int every = 1;
  std::int64_t id = -1;
};

struct Scenario {
  std::string file;  ///< where it was loaded from
  std::string name;
  double duration_s = 0.0;
  std::string robot_path;               ///< resolved
  std::string cell_path;                ///< resolved
  std::vector<std::string> task_paths;  ///< one or two, resolved
  ScenarioLaw law = ScenarioLaw::kQp;
  ScenarioBus bus = ScenarioBus::kMemory;
  std::string people_path;  ///< resolved; empty when the people are inline (or nobody)
  sim::PeopleScript people;
  std::vector<BoardFault> faults;
  std::vector<FrameDropFault> drops;  ///< [[fault]] tables with kind = "drop"
  firmware::SkillLimits limits;       ///< [[limit]] tables: one-sided limits per arm and skill
  firmware::ControlTuning tuning;     ///< [thresholds] and [gains]: overrides of the defaults
  std::uint64_t seed = 1;             ///< the simulated boards' noise
};

/// Loaders; never throw. On failure `out` is unchanged and message() is
/// "file:line:col: sentence". The referenced robot, cell and task files are not read here,
/// only the people file (so its errors carry its own file name).
[[nodiscard]] control::ModelLoadResult load_scenario_file(const std::string& path, Scenario& out);
[[nodiscard]] control::ModelLoadResult load_scenario_string(std::string_view text,
                                                            const std::string& source_name,
                                                            const std::string& base_dir,
                                                            Scenario& out);

}  // namespace tcss::scenario

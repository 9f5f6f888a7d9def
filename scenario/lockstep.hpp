// The lockstep run of a scenario (docs/scenarios.md): the emulated IRC5 running the task
// programs, the firmware's ControlCycle (sensing with the simulated IR boards against the
// scenario's people and work cell, the control stage with the chosen law), and the emulated
// axes computer, on in-memory buses and a fake clock, one 4 ms tick after the other. The same
// scenario gives the same outputs, byte for byte.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "scenario/scenario_file.hpp"
#include "sim/irc5_runtime.hpp"

namespace tcss::scenario {

/// One skill of one arm as the emulated IRC5 ran it (run events kSkillStart / kSkillEnd).
struct SkillSpan {
  int number = 0;          ///< 1-based, in program order
  std::string const_type;  ///< the six-character constType
  std::string rel_type;    ///< relType of a dual-arm skill, else empty
  double start_s = -1.0;
  double end_s = -1.0;  ///< -1: never ended
};

struct RunSummary {
  std::string scenario;
  std::string law;
  bool completed = false;         ///< every program ran to its end
  double completion_time_s = -1;  ///< when the last program ended; -1: not completed
  std::string irc5_error;         ///< why the emulated IRC5 failed, if it did
  std::int64_t ticks = 0;
  bool anyone = false;                 ///< at least one person in the scenario
  double min_distance_m = 0.0;         ///< person surface to robot link surface, over the run
  std::array<double, 2> max_danger{};  ///< per arm, over ticks with a measured danger
  std::array<std::int64_t, 2> forced_danger_ticks{};  ///< danger forced to maximum (stale board)
  std::array<std::int64_t, 2> relaxed_ticks{};        ///< some constraint relaxed (cs = 0)
  std::array<std::int64_t, 2> modified_ticks{};       ///< the law made the set point
  int suspensions = 0;
  int resumptions = 0;
  std::array<std::vector<SkillSpan>, 2> skills{};
  std::uint64_t deadline_misses = 0;
  std::uint32_t firmware_faults = 0;  ///< the supervisor's fault bits, OR-ed over the run
  std::int64_t fault_ticks = 0;       ///< ticks with a fault bit set
  std::uint64_t frames_logged = 0;
};

/// Runs `s` and writes frames.log, trace.csv and summary.json into `out_dir` (created).
/// Throws std::runtime_error with a readable message when a file the scenario names cannot be
/// loaded or the output cannot be written (init time; the loop itself does not throw).
RunSummary run_lockstep(const Scenario& s, const std::string& out_dir);

/// The skills of both programs with their start and end times, the suspensions and
/// resumptions, and the completion time, from the emulated IRC5's run events.
void collect_skills(const sim::Irc5Runtime& rt, RunSummary& sum);

/// summary.json of a run (docs/scenarios.md), "mode": "lockstep".
nlohmann::ordered_json summary_json(const RunSummary& s, const Scenario& sc);

}  // namespace tcss::scenario

// The real-time run of a scenario (docs/scenarios.md): the firmware as its own process
// (tcss-firmware, started here) and the simulated world (scenario/world.hpp) in this process,
// on the sim transport or on SocketCAN interfaces, each with its own 4 ms wall-clock cycle.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "hal/bus_factory.hpp"
#include "scenario/lockstep.hpp"
#include "scenario/scenario_file.hpp"

namespace tcss::scenario {

struct RealtimeOptions {
  hal::Transport transport = hal::Transport::kSim;
  /// sensor, controller, axes bus (interfaces for SocketCAN, segment names for sim)
  std::array<std::string, 3> buses{"vcan0", "vcan1", "vcan2"};
  std::string firmware_path;               ///< the tcss-firmware binary
  std::vector<std::string> firmware_args;  ///< appended to its command line
  int world_priority = 70;     ///< SCHED_FIFO of the world's loop (0: normal scheduling)
  bool lock_memory = true;     ///< mlockall in the world's process
  int firmware_priority = 80;  ///< passed to tcss-firmware --priority
  double ready_timeout_s = 20.0;
};

/// Runs `s` in real time and writes into `out_dir`: frames.log (the firmware's log of the three
/// buses), trace.csv (the world's samples joined with the firmware's per-tick trace, lockstep's
/// columns), summary.json, and firmware/ (the firmware's own summary.json, trace.csv and output).
/// Throws std::runtime_error when the run cannot start (a file, a bus, the firmware binary) or the
/// outputs cannot be written.
RunSummary run_realtime(const Scenario& s, const RealtimeOptions& opt, const std::string& out_dir);

/// tcss-firmware next to the running binary (…/bin/tcss-scenario → …/bin/tcss-firmware), else
/// "tcss-firmware" (looked up on PATH).
std::string default_firmware_path();

}  // namespace tcss::scenario

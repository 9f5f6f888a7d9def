// The real-time runner: opens the buses, starts the task table's threads (rx per bus,
// control, telemetry), runs the 4 ms cycle until the duration ends or SIGINT/SIGTERM, then
// writes summary.json and flushes the frame log. Init and exit code; the cycle itself is
// ControlCycle.
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "firmware/control_cycle.hpp"
#include "firmware/telemetry_stats.hpp"
#include "hal/bus_factory.hpp"
#include "hal/rt_setup.hpp"

namespace tcss::firmware {

/// One row of the task table (docs/architecture.md): all threads the firmware creates.
struct TaskSpec {
  const char* name;
  std::int64_t period_us;  ///< 0: event-driven
  std::int64_t budget_us;  ///< execution budget per activation (0: none)
  int priority;            ///< SCHED_FIFO priority (0: SCHED_OTHER)
};

inline constexpr TaskSpec kTaskTable[] = {
    {"rx-sensor", 0, 0, 70},       {"rx-controller", 0, 0, 70}, {"rx-axes", 0, 0, 70},
    {"control", 4'000, 1'000, 80}, {"telemetry", 20'000, 0, 0},
};

/// Receives every CycleRecord the telemetry task drains (off the cycle path, telemetry thread
/// only; it may allocate). Used by measurement harnesses that need per-tick data.
class CycleRecordSink {
 public:
  virtual ~CycleRecordSink() = default;
  virtual void on_record(const CycleRecord& r) = 0;
};

/// The receive options (filters) of bus `bus`'s rx handle: what the firmware takes from it.
[[nodiscard]] hal::CanBusOptions bus_rx_options(int bus);

struct RuntimeConfig {
  hal::Transport transport = hal::Transport::kSim;
  std::array<std::string, kBuses> bus_names{"vcan0", "vcan1", "vcan2"};
  double duration_s = 10.0;  ///< 0: until SIGINT/SIGTERM
  std::string out_dir;       ///< frames.log and summary.json go here ("" = none)
  std::string run_name = "run";
  hal::RtOptions rt{};
  int control_cpu = -1;
  CycleConfig cycle{};
  bool quiet = false;
  std::string ready_file;   ///< created once the buses are open and the tasks run ("" = none)
  SensingConfig sensing{};  ///< robot model and work cell, loaded by main() (enabled = wired)
  /// The set-point law and the controller protocol (needs sensing.robot; off = pass-through).
  bool control_enabled = false;
  ControlStageConfig control{};
  CycleRecordSink* record_sink = nullptr;  ///< per-tick records, telemetry thread (optional)
  /// The per-tick trace (firmware/telemetry_trace.hpp), written by the telemetry task ("" = none).
  std::string trace_path;
};

struct RuntimeResult {
  TelemetryStats stats;
  std::array<hal::CanBusStats, kBuses> bus_stats{};
  std::array<BusCounters, kBuses> bus{};
  /// Per bus: frames the rx task received (and logged) but dropped because the ring was full.
  std::array<std::uint64_t, kBuses> ring_full{};
  /// Per bus: frames received (and logged) after the last tick took its inputs, still in the
  /// ring when the run ended. Received = rx + ring_full + unread.
  std::array<std::uint64_t, kBuses> unread{};
  hal::TimerStats timer{};
  hal::RtReport rt{};
  std::uint64_t telemetry_drops = 0;
  std::uint64_t ticks = 0;            ///< ticks run (records drained + telemetry_drops)
  std::uint64_t trace_rows = 0;       ///< rows written to the trace
  std::uint64_t trace_rows_lost = 0;  ///< ticks without a row: telemetry drops + write errors
  std::uint64_t log_frames_lost = 0;
  std::uint64_t log_frames_written = 0;
  double duration_s = 0.0;
};

/// Runs the firmware. Returns 0 on a clean run, 1 if the run could not start (error set).
int run_realtime(const RuntimeConfig& cfg, RuntimeResult& result, std::string& error);

/// Requests a clean stop (async-signal-safe).
void request_stop() noexcept;

/// summary.json (docs/logs.md) of a finished run.
std::string summary_json(const RuntimeConfig& cfg, const RuntimeResult& r);

}  // namespace tcss::firmware

// Bench replay (docs/replay.md): a candump log of the three buses is fed back to the firmware.
//
//   lockstep (default)  the firmware's own ControlCycle runs in virtual time (FakeClock) in
//                       this process: tick k is due at t0 + k·period, t0 the first frame's time
//                       (or another grid, ReplayOptions::phase); before each tick the recorded
//                       input frames stamped up to its due time are pushed into the cycle's rx
//                       rings, exactly as the rx tasks would; what the cycle sends is captured
//                       on in-memory buses (one per bus, so answers on any bus are seen).
//   realtime            the recorded input frames go out on the configured buses at their
//                       recorded times (absolute clock_nanosleep on CLOCK_MONOTONIC) to a
//                       firmware that is already running; the lateness of every send is
//                       measured and the firmware's outputs are captured from the buses.
//
// Either way the produced outputs are compared with the log's recorded outputs: frames the
// firmware sends (FrameSpec sender "TCSS") on their bus. Lockstep pairs them per tick and per
// CAN ID in order; realtime per CAN ID in order. Init-time / tool code: allocates, reads files.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "firmware/control_cycle.hpp"
#include "firmware/control_stage.hpp"
#include "firmware/sensor_path.hpp"
#include "hal/bus_factory.hpp"
#include "hal/candump_log.hpp"

namespace tcss::firmware {

/// "sensor", "controller", "axes" (bus index 0..2); nullptr-safe for other values.
[[nodiscard]] const char* replay_bus_name(int bus) noexcept;
/// Parses "IFACE=BUS" (BUS: sensor, controller, axes or 0..2). False with a sentence in error.
[[nodiscard]] bool parse_replay_map(const std::string& text, std::string& iface, int& bus,
                                    std::string& error);

/// How the tick grid is placed against the log's time.
enum class ReplayPhase : std::uint8_t {
  kAuto,        ///< kOutputs when the log has recorded outputs, else kFirstFrame (default)
  kFirstFrame,  ///< tick 0 due at the first frame's timestamp
  kOutputs,     ///< the recording firmware's own grid, from its recorded outputs' times
  kOffset,      ///< tick 0 due at the first frame + phase_offset_ns
};

/// What a frame of the log is to the firmware.
enum class FrameRole : std::uint8_t {
  kInput,    ///< the firmware receives it (passes its rx filter of that bus)
  kOutput,   ///< the firmware sends it (a recorded output)
  kIgnored,  ///< a known frame of that bus the firmware neither sends nor receives
  kUnknown,  ///< an ID no driver declares on that bus
};

/// Classifies a frame on bus `bus` by the drivers' frame tables and the firmware's rx filters.
[[nodiscard]] FrameRole classify_replay_frame(int bus, const hal::CanFrame& f) noexcept;

struct ReplayOptions {
  CycleConfig cycle{};
  /// Log interface name → bus index. Default: vcan0 sensor, vcan1 controller, vcan2 axes
  /// (tcss's own logs and `make run`).
  std::vector<std::pair<std::string, int>> map{{"vcan0", 0}, {"vcan1", 1}, {"vcan2", 2}};
  ReplayPhase phase = ReplayPhase::kAuto;
  std::int64_t phase_offset_ns = 0;
  bool lenient = false;  ///< skip and count bad lines, unknown IDs, unmapped interfaces
  hal::TimeOrder time_order = hal::TimeOrder::kGlobal;
  std::size_t max_diffs = 20;  ///< differences kept in the report (all are counted)
  std::string outputs_path;    ///< write the produced outputs as a candump log ("" = no)
  std::size_t max_kept_messages = 20;
  /// Lockstep: the sensing phase (robot model placed in the cell, work cell) and the control
  /// stage, wired as tcss-firmware wires them with --robot/--cell and as a scenario run does
  /// (docs/scenarios.md). Off by default: the pass-through firmware of --no-sensors.
  SensingConfig sensing{};
  bool control_enabled = false;  ///< needs sensing.enabled; answers go out on the controller bus
  ControlStageConfig control{};
  /// With the sensing phase: run it, and the kinematics at the controller's set points, on
  /// the reading thread up to 512 ticks ahead of the cycle (TickAhead; the same outputs). False:
  /// everything on the replay's own thread, as the firmware runs it.
  bool ahead = true;
  /// Lockstep: called with every tick's CycleRecord, in order (tests; null: none).
  std::function<void(const CycleRecord&)> on_record;
};

/// Real-time mode: where the frames go.
struct ReplayRealtimeOptions {
  hal::Transport transport = hal::Transport::kSim;
  std::array<std::string, kBuses> bus_names{"vcan0", "vcan1", "vcan2"};
  int priority = 70;  ///< SCHED_FIFO priority of the sending thread (0: normal)
  bool lock_memory = true;
  std::int64_t lead_ns = 200'000'000;    ///< first frame goes out this long after the start
  std::int64_t settle_ns = 200'000'000;  ///< outputs are captured this long after the last send
};

/// One difference between recorded and produced outputs.
struct ReplayDiff {
  enum class Kind : std::uint8_t { kDiffers, kMissing, kExtra };
  Kind kind = Kind::kDiffers;
  std::int64_t tick = 0;  ///< lockstep tick (realtime: -1)
  int bus = 0;
  std::uint32_t id = 0;
  std::uint32_t index = 0;    ///< n-th frame of this ID in the tick (realtime: in the run)
  std::string field;          ///< signal name (docs/tcss.dbc), "len", "flags" or "byte N"
  int byte = -1;              ///< first differing payload byte, -1 if none
  std::int64_t recorded = 0;  ///< raw value of the field (signals: the integer on the wire)
  std::int64_t produced = 0;
  std::int64_t t_recorded_ns = 0;
  std::int64_t t_produced_ns = 0;
  std::uint64_t line = 0;  ///< line of the recorded frame (0 for extra frames)
};

struct ReplayCounts {
  std::uint64_t identical = 0;
  std::uint64_t differing = 0;
  std::uint64_t differing_e2e_only = 0;  ///< of those: only the E2E counter and CRC differ
  std::uint64_t missing = 0;             ///< recorded, not produced
  std::uint64_t extra = 0;               ///< produced, not recorded
  [[nodiscard]] bool clean() const noexcept { return differing == 0 && missing == 0 && extra == 0; }
};

struct ReplayLateness {
  std::uint64_t frames = 0;
  std::int64_t p50_ns = 0, p99_ns = 0, max_ns = 0;
  std::uint64_t send_failures = 0;
};

struct ReplayReport {
  std::string mode;  ///< "lockstep" or "realtime"
  /// Lockstep: what ran in the cycle: "pass-through", "sensing" or "sensing, control <law>
  /// (<response>)"; realtime: empty (the firmware runs elsewhere).
  std::string firmware;
  bool bad_input = false;  ///< the replay stopped at bad input (the counts are up to there)
  std::string log;
  hal::CandumpReadStats read{};  ///< the reader's counts (lines read, skipped per reason)
  std::vector<std::string> interfaces;
  std::uint64_t inputs = 0;            ///< frames fed to the firmware
  std::uint64_t recorded_outputs = 0;  ///< frames of the log the firmware sent
  std::uint64_t ignored = 0;           ///< known frames the firmware neither sends nor takes
  std::uint64_t inputs_after_last_tick = 0;
  std::uint64_t skipped_unknown_id = 0;  ///< lenient: frames with an ID unknown on their bus
  std::uint64_t skipped_unmapped = 0;    ///< lenient: frames on an interface not mapped
  std::vector<std::string> skipped_messages;
  std::array<std::uint64_t, kBuses> inputs_per_bus{};
  std::array<std::uint64_t, kBuses> recorded_per_bus{};
  std::array<std::uint64_t, kBuses> produced_per_bus{};
  std::uint64_t produced_outputs = 0;
  std::uint64_t ticks = 0;
  std::int64_t period_ns = 0;
  std::int64_t t_first_ns = 0;  ///< log time of the first frame
  std::int64_t t_last_ns = 0;
  std::int64_t t_tick0_ns = 0;  ///< due time of tick 0 (log time)
  std::string tick_grid;        ///< "first-frame", "outputs" or "offset"
  double wall_s = 0.0;          ///< how long the replay took
  ReplayCounts total{};
  std::array<ReplayCounts, kBuses> per_bus{};
  std::vector<ReplayDiff> diffs;      ///< the first max_diffs, first divergence first
  ReplayLateness lateness{};          ///< realtime only
  std::uint64_t firmware_faults = 0;  ///< latched Fault bits at the end (lockstep)

  /// Lines that became frames the replay used (inputs + recorded outputs + ignored).
  [[nodiscard]] std::uint64_t lines_used() const noexcept {
    return inputs + recorded_outputs + ignored;
  }
  /// Lines not used: bad lines the reader skipped plus frames skipped by the replay.
  [[nodiscard]] std::uint64_t lines_skipped() const noexcept {
    return read.skipped_lines + skipped_unknown_id + skipped_unmapped;
  }
  [[nodiscard]] bool identical() const noexcept { return total.clean(); }
};

/// Exit status of tcss-replay (docs/replay.md).
inline constexpr int kReplayIdentical = 0;
inline constexpr int kReplayDiffers = 1;
inline constexpr int kReplayBadInput = 2;
inline constexpr int kReplayFailed = 3;  ///< realtime: a bus could not be opened

/// Lockstep replay of `path` ("-" reads stdin: no first pass, so kAuto means kFirstFrame). Returns
/// kReplayIdentical, kReplayDiffers or kReplayBadInput (error = "file:line:col: sentence").
int replay_lockstep(const std::string& path, const ReplayOptions& opt, ReplayReport& report,
                    std::string& error);
/// Same over an in-memory text (tests, benchmarks); `name` stands for the file in messages.
int replay_lockstep_text(std::string text, const std::string& name, const ReplayOptions& opt,
                         ReplayReport& report, std::string& error);

/// Real-time replay of `path` to a running firmware. Also kReplayFailed.
int replay_realtime(const std::string& path, const ReplayOptions& opt,
                    const ReplayRealtimeOptions& rt, ReplayReport& report, std::string& error);

/// The report as JSON (docs/replay.md) and as a readable text summary.
[[nodiscard]] std::string replay_json(const ReplayReport& r);
[[nodiscard]] std::string replay_text(const ReplayReport& r);

}  // namespace tcss::firmware

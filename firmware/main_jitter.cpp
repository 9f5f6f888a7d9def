// tcss-jitter: one measurement segment of `make jitter` (scripts/jitter.sh, docs/timing.md).
// Runs the firmware's real-time runner (its rx, control and telemetry tasks, the real cycle
// with the sensing phase and the control stage attached) against the emulated peers started by
// the script, with per-phase CPU timing on, and writes per-tick data for the report:
//
//   DIR/ticks.csv      one row per tick: wake-up latency, execution time, per-phase wall and
//                      thread CPU time, deadline miss / catch-up / skipped flags
//   DIR/setpoints.csv  one row per forwarded set point: its controller frame's time on the
//                      controller bus, the forwarded frame's time on the axes bus, and the due
//                      time of the tick that forwarded it
//   DIR/sensor.csv     one row per sensor-board reading frame: its time on the sensor bus, the
//                      due time of the tick that consumed it and the time of that tick's first
//                      set-point frame on the axes bus
//   DIR/summary.json   the firmware's summary (docs/logs.md) plus the set-point matching counts
//   DIR/frames.log     the firmware's frame log
#include <sys/stat.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "control/robot_model.hpp"
#include "control/work_cell.hpp"
#include "drivers/axes/axes_link.hpp"
#include "drivers/controller/controller_link.hpp"
#include "drivers/ir_board/ir_board.hpp"
#include "firmware/runtime.hpp"
#include "hal/clock.hpp"

namespace {

constexpr const char* kUsage = R"(usage: tcss-jitter --out DIR [options]

One tcss segment of the jitter report (make jitter, docs/timing.md): runs the firmware's
real-time runner for --duration-s with per-phase thread CPU timing, by default with the
sensing phase and the control stage attached as tcss-firmware runs them, against the peers
started by the caller (scripts/jitter.sh: the emulated IRC5 running the tray task on the
controller bus, the simulated IR boards with the default scenario's people, the emulated axes
computer). Writes DIR/ticks.csv, DIR/setpoints.csv, DIR/sensor.csv, DIR/summary.json and
DIR/frames.log.

options:
  --out DIR             output directory (required)
  --duration-s S        run time (default 10)
  --transport T         socketcan | sim (default sim)
  --sensor-bus NAME     (default vcan0)  --controller-bus NAME (default vcan1)
  --axes-bus NAME       (default vcan2)
  --priority N          SCHED_FIFO priority of the control task (default 80)
  --cpu N               pin the control task to CPU N
  --robot PATH          robot model with the spot layout (default config/robot/yumi.toml)
  --cell PATH           work cell (default config/cell/default.toml)
  --law qp|nullspace    set-point law of the control stage (default qp)
  --no-control          sensing only: set points pass through unmodified
  --no-sensors          neither sensing nor control (the pass-through firmware)
  --ready-file PATH     created once the firmware runs
  -h, --help            this text
)";

[[noreturn]] void usage_error(const std::string& msg) {
  std::fprintf(stderr, "tcss-jitter: %s\n(see tcss-jitter --help)\n", msg.c_str());
  std::exit(2);
}

/// Keeps every cycle record (telemetry thread; storage reserved up front).
class RecordStore final : public tcss::firmware::CycleRecordSink {
 public:
  explicit RecordStore(std::size_t n) { records_.reserve(n); }
  void on_record(const tcss::firmware::CycleRecord& r) override { records_.push_back(r); }
  [[nodiscard]] const std::vector<tcss::firmware::CycleRecord>& records() const { return records_; }

 private:
  std::vector<tcss::firmware::CycleRecord> records_;
};

/// A joint-stream frame seen on a bus: arm, the stream's seq, flags and the bus time stamp.
struct Seen {
  int arm;
  std::uint32_t seq;
  std::uint8_t flags;
  std::int64_t t_ns;
};

Seen seen_of(const tcss::hal::CanFrame& f, std::uint32_t left_id) {
  Seen s{};
  s.arm = f.id == left_id ? 0 : 1;
  std::memcpy(&s.seq, f.data.data() + 4, 4);  // little endian on the wire and here (x86)
  s.flags = f.data[3];
  s.t_ns = f.t_rx_ns;
  return s;
}

/// A sensor board's reading frame seen on the sensor bus.
struct SensorSeen {
  int board;
  std::int64_t t_ns;
};

}  // namespace

int main(int argc, char** argv) {
  using namespace tcss;
  firmware::RuntimeConfig cfg;
  cfg.duration_s = 10.0;
  cfg.quiet = true;
  cfg.run_name = "jitter";
  cfg.cycle.phase_cpu_time = true;
  std::string robot_path = control::kDefaultRobotModelPath;
  std::string cell_path = control::kDefaultWorkCellPath;
  bool sensors = true;
  bool control_on = true;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> const char* {
      if (i + 1 >= argc) usage_error(a + " needs a value");
      return argv[++i];
    };
    if (a == "-h" || a == "--help") {
      std::fputs(kUsage, stdout);
      return 0;
    } else if (a == "--out") {
      cfg.out_dir = value();
    } else if (a == "--duration-s") {
      cfg.duration_s = std::atof(value());
      if (cfg.duration_s <= 0) usage_error("--duration-s must be positive");
    } else if (a == "--transport") {
      if (!hal::parse_transport(value(), cfg.transport)) usage_error("bad --transport");
    } else if (a == "--sensor-bus") {
      cfg.bus_names[0] = value();
    } else if (a == "--controller-bus") {
      cfg.bus_names[1] = value();
    } else if (a == "--axes-bus") {
      cfg.bus_names[2] = value();
    } else if (a == "--priority") {
      cfg.rt.fifo_priority = std::atoi(value());
    } else if (a == "--cpu") {
      cfg.control_cpu = std::atoi(value());
    } else if (a == "--robot") {
      robot_path = value();
    } else if (a == "--cell") {
      cell_path = value();
    } else if (a == "--law") {
      const std::string v = value();
      if (v == "qp") {
        cfg.control.law = firmware::LawKind::kQp;
      } else if (v == "nullspace") {
        cfg.control.law = firmware::LawKind::kNullSpace;
      } else {
        usage_error("--law must be qp or nullspace, not '" + v + "'");
      }
    } else if (a == "--no-control") {
      control_on = false;
    } else if (a == "--no-sensors") {
      sensors = false;
    } else if (a == "--ready-file") {
      cfg.ready_file = value();
    } else {
      usage_error("unknown option '" + a + "'");
    }
  }
  if (cfg.out_dir.empty()) usage_error("--out DIR is required");
  if (sensors) {
    // Init time, as tcss-firmware: the model placed in the cell; a bad file stops here.
    control::ModelLoadResult res = control::load_robot_model_file(robot_path, cfg.sensing.robot);
    if (!res.ok()) usage_error(res.message());
    control::WorkCellConfig cell;
    res = control::load_work_cell_file(cell_path, cell);
    if (!res.ok()) usage_error(res.message());
    control::apply_robot_base(cell.T_world_robot, cfg.sensing.robot);
    cfg.sensing.cell = cell.cell;
    cfg.sensing.filter_tolerance_m = cell.filter_tolerance_m;
    cfg.sensing.enabled = true;
    cfg.control_enabled = control_on;
  }
  ::mkdir(cfg.out_dir.c_str(), 0755);

  // Observers of the set-point path, outside the firmware: the controller's frames on the
  // controller bus and the firmware's on the axes bus, with the transport's time stamps.
  std::string err;
  hal::CanBusOptions co;
  co.error_frames = false;
  co.filter_count = 1;
  co.filters[0] = {drivers::controller::kSetpointLeftId, 0x7FE, false, true};
  auto ctl = hal::open_can_bus(cfg.transport, cfg.bus_names[1], co, err);
  hal::CanBusOptions ao = co;
  ao.filters[0] = {drivers::axes::kSetpointLeftId, 0x7FE, false, true};
  auto axs = ctl ? hal::open_can_bus(cfg.transport, cfg.bus_names[2], ao, err) : nullptr;
  // ... and the sensor boards' reading frames on the sensor bus.
  hal::CanBusOptions so = co;
  so.filters[0] = {drivers::ir_board::kReadingBaseId, 0x7E0, false, true};
  auto sen = axs ? hal::open_can_bus(cfg.transport, cfg.bus_names[0], so, err) : nullptr;
  if (!ctl || !axs || !sen) {
    std::fprintf(stderr, "tcss-jitter: cannot open the observer buses: %s\n", err.c_str());
    return 1;
  }
  const auto ticks = static_cast<std::size_t>(cfg.duration_s * 1e9 / cfg.cycle.period_ns) + 16;
  std::vector<Seen> ctl_seen, axes_seen;
  std::vector<SensorSeen> sensor_seen;
  ctl_seen.reserve(2 * ticks + 1024);
  axes_seen.reserve(4 * ticks + 1024);
  sensor_seen.reserve(16 * ticks + 1024);
  std::atomic<bool> stop{false};
  std::thread observer([&] {
    hal::CanFrame f;
    while (!stop.load(std::memory_order_relaxed)) {
      (void)ctl->wait_for_frame(1'000'000);
      while (ctl->try_receive(f) == hal::IoResult::kOk)
        ctl_seen.push_back(seen_of(f, drivers::controller::kSetpointLeftId));
      while (axs->try_receive(f) == hal::IoResult::kOk)
        axes_seen.push_back(seen_of(f, drivers::axes::kSetpointLeftId));
      while (sen->try_receive(f) == hal::IoResult::kOk)
        sensor_seen.push_back(
            {static_cast<int>(f.id - drivers::ir_board::kReadingBaseId), f.t_rx_ns});
    }
  });

  // What one read of the thread CPU clock costs here: each phase's CPU time includes about
  // one such read (reported with the figures).
  std::int64_t cpu_read_ns = 0;
  {
    constexpr int kReads = 2'000;
    const std::int64_t t0 = hal::monotonic_now_ns();
    std::int64_t sink = 0;
    for (int i = 0; i < kReads; ++i)
      sink += hal::thread_cpu_now_ns() & 1;
    cpu_read_ns = (hal::monotonic_now_ns() - t0 - (sink < 0 ? 1 : 0)) / kReads;
  }

  RecordStore store(ticks);
  cfg.record_sink = &store;
  firmware::RuntimeResult result;
  const int rc = firmware::run_realtime(cfg, result, err);
  stop.store(true);
  observer.join();
  if (rc != 0) {
    std::fprintf(stderr, "tcss-jitter: %s\n", err.c_str());
    return 1;
  }
  hal::CanFrame f;
  while (ctl->try_receive(f) == hal::IoResult::kOk)
    ctl_seen.push_back(seen_of(f, drivers::controller::kSetpointLeftId));
  while (axs->try_receive(f) == hal::IoResult::kOk)
    axes_seen.push_back(seen_of(f, drivers::axes::kSetpointLeftId));
  while (sen->try_receive(f) == hal::IoResult::kOk)
    sensor_seen.push_back({static_cast<int>(f.id - drivers::ir_board::kReadingBaseId), f.t_rx_ns});

  // ticks.csv
  const auto& recs = store.records();
  {
    std::ofstream out(cfg.out_dir + "/ticks.csv");
    out << "tick,t_due_ns,latency_ns,exec_ns,deadline_miss,catch_up,skipped_before";
    for (int p = 0; p < firmware::kTickPhases; ++p)
      out << ",wall_" << firmware::tick_phase_name(p) << "_ns";
    for (int p = 0; p < firmware::kTickPhases; ++p)
      out << ",cpu_" << firmware::tick_phase_name(p) << "_ns";
    out << "\n";
    for (const auto& r : recs) {
      out << r.tick << ',' << r.t_due_ns << ',' << r.latency_ns << ',' << r.exec_ns << ','
          << (r.deadline_miss ? 1 : 0) << ',' << (r.catch_up ? 1 : 0) << ',' << r.skipped_before;
      for (int p = 0; p < firmware::kTickPhases; ++p)
        out << ',' << r.phases.wall_ns[static_cast<std::size_t>(p)];
      for (int p = 0; p < firmware::kTickPhases; ++p)
        out << ',' << r.phases.cpu_ns[static_cast<std::size_t>(p)];
      out << "\n";
    }
  }

  // setpoints.csv: controller set point (arm, seq) → the forwarded one on the axes bus.
  // The consuming tick is the first tick due at or after the controller frame's time stamp
  // (inputs are assigned to ticks by time stamp).
  std::uint64_t sent_in_window = 0, matched = 0, holds = 0;
  {
    std::map<std::pair<int, std::uint32_t>, std::int64_t> fwd;
    for (const Seen& s : axes_seen) {
      if ((s.flags & drivers::kJointHold) != 0) {
        ++holds;
        continue;
      }
      fwd.emplace(std::make_pair(s.arm, s.seq), s.t_ns);
    }
    const std::int64_t period = cfg.cycle.period_ns;
    const std::int64_t t0 =
        recs.empty()
            ? 0
            : recs.front().t_due_ns - static_cast<std::int64_t>(recs.front().tick) * period;
    const std::int64_t t_end = recs.empty() ? 0 : recs.back().t_due_ns;
    std::ofstream out(cfg.out_dir + "/setpoints.csv");
    out << "arm,seq,t_controller_ns,t_axes_ns,t_due_ns\n";
    for (const Seen& s : ctl_seen) {
      // Only set points the firmware had a tick for: stamped before its last tick's due time.
      if (recs.empty() || s.t_ns <= recs.front().t_due_ns - period || s.t_ns > t_end) continue;
      ++sent_in_window;
      auto it = fwd.find({s.arm, s.seq});
      if (it == fwd.end()) continue;
      ++matched;
      const std::int64_t k = (s.t_ns - t0 + period - 1) / period;  // first due >= t_ns
      out << s.arm << ',' << s.seq << ',' << s.t_ns << ',' << it->second << ',' << t0 + k * period
          << "\n";
    }
  }

  // sensor.csv: a board's reading frame on the sensor bus → the first set-point frame the
  // firmware sent on the axes bus in the tick that consumed it (the first tick due at or after
  // the frame's time stamp; every tick sends one per arm, forwarded or hold).
  std::uint64_t readings_in_window = 0, readings_matched = 0;
  {
    std::vector<std::int64_t> t_axes;
    t_axes.reserve(axes_seen.size());
    for (const Seen& s : axes_seen)
      t_axes.push_back(s.t_ns);
    std::sort(t_axes.begin(), t_axes.end());
    const std::int64_t period = cfg.cycle.period_ns;
    const std::int64_t t0 =
        recs.empty()
            ? 0
            : recs.front().t_due_ns - static_cast<std::int64_t>(recs.front().tick) * period;
    const std::int64_t t_end = recs.empty() ? 0 : recs.back().t_due_ns;
    std::ofstream out(cfg.out_dir + "/sensor.csv");
    out << "board,t_sensor_ns,t_due_ns,t_axes_ns\n";
    for (const SensorSeen& s : sensor_seen) {
      if (recs.empty() || s.t_ns <= recs.front().t_due_ns - period || s.t_ns > t_end) continue;
      ++readings_in_window;
      const std::int64_t due = t0 + (s.t_ns - t0 + period - 1) / period * period;
      const auto it = std::lower_bound(t_axes.begin(), t_axes.end(), due);
      // The consuming tick's own send: before the next tick is due plus a period of slack.
      if (it == t_axes.end() || *it >= due + 2 * period) continue;
      ++readings_matched;
      out << s.board << ',' << s.t_ns << ',' << due << ',' << *it << "\n";
    }
  }

  nlohmann::json j = nlohmann::json::parse(firmware::summary_json(cfg, result));
  j["records"] = recs.size();
  j["cpu_clock_read_ns"] = cpu_read_ns;
  j["setpoints"] = {{"sent_in_window", sent_in_window},
                    {"matched", matched},
                    {"unmatched", sent_in_window - matched},
                    {"hold_frames_seen", holds},
                    {"observer_overflows_controller", ctl->stats().rx_overflows},
                    {"observer_overflows_axes", axs->stats().rx_overflows}};
  j["sensor_readings"] = {{"seen_in_window", readings_in_window},
                          {"matched", readings_matched},
                          {"unmatched", readings_in_window - readings_matched},
                          {"observer_overflows_sensor", sen->stats().rx_overflows}};
  j["firmware_setup"] = !cfg.sensing.enabled  ? "pass-through"
                        : cfg.control_enabled ? std::string("sensing, control ") +
                                                    firmware::to_string(cfg.control.law)
                                              : std::string("sensing");
  std::ofstream(cfg.out_dir + "/summary.json") << j.dump(2) << "\n";
  std::printf(
      "tcss-jitter: %zu ticks, %llu set points matched of %llu, %llu sensor readings matched "
      "of %llu\n",
      recs.size(), static_cast<unsigned long long>(matched),
      static_cast<unsigned long long>(sent_in_window),
      static_cast<unsigned long long>(readings_matched),
      static_cast<unsigned long long>(readings_in_window));
  return 0;
}

// Lockstep replay speed on the default scenario's traffic (docs/replay.md): the tray task of
// thesis section 6.4 with two people, run once by the lockstep scenario runner
// (scenarios/default.toml), is the unit of a one-hour bench log: its input frames (the IR
// boards' readings and status, the emulated IRC5's set points and protocol requests, the axes
// feedback) are repeated back to back with shifted time stamps, the task done again and again
// as a bench would record a long shift. The firmware's outputs for that hour are made by one
// lockstep replay of the inputs on the scenario firmware's tick grid (every repetition gives
// the scenario's outputs again, apart from the E2E counters running on) and merged into the
// log as its recorded outputs, so the timed replay does the whole job: reading, feeding the
// cycle with sensing (the IR pipeline against the robot model and work cell) and the QP
// control stage attached, and comparing every output. The log is built in /tmp once and kept
// (TCSS_SCENARIO_BENCH_LOG overrides the path). Counters: frames, log seconds, wall seconds,
// x_realtime (log seconds per wall second; the target is >= 500, i.e. < 7.2 s for the hour),
// and the firmware's latched faults after the hour.
#include <benchmark/benchmark.h>
#include <sys/stat.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "control/robot_model.hpp"
#include "control/work_cell.hpp"
#include "firmware/replay.hpp"
#include "hal/candump_log.hpp"
#include "scenario/lockstep.hpp"
#include "scenario/scenario_file.hpp"
#include "scenario_replay.hpp"

namespace {

using tcss::firmware::ReplayOptions;
using tcss::firmware::ReplayReport;

constexpr std::int64_t kPeriodNs = 4'000'000;
constexpr std::int64_t kHourNs = 3600LL * 1'000'000'000;

[[noreturn]] void die(const std::string& msg) {
  std::fprintf(stderr, "scenario_replay_bench: %s\n", msg.c_str());
  std::exit(1);
}

bool exists(const std::string& p) {
  struct stat st {};
  return ::stat(p.c_str(), &st) == 0;
}

const tcss::scenario::Scenario& default_scenario() {
  static const tcss::scenario::Scenario s = [] {
    tcss::scenario::Scenario sc;
    const std::string path = std::string(TCSS_SOURCE_DIR) + "/scenarios/default.toml";
    const auto r = tcss::scenario::load_scenario_file(path, sc);
    if (!r.ok()) die(r.message());
    return sc;
  }();
  return s;
}

/// The replay options of a scenario run: its buses' names, its robot and cell, its law.
ReplayOptions scenario_options(const tcss::scenario::Scenario& s) {
  ReplayOptions o;
  std::string err;
  if (!tcss::test::scenario_replay_options(s, o, err)) die(err);
  // As the scenario runner: the control stage always, the baselines by its response.
  o.control_enabled = true;
  o.control.law = s.law == tcss::scenario::ScenarioLaw::kNullSpace
                      ? tcss::firmware::LawKind::kNullSpace
                      : tcss::firmware::LawKind::kQp;
  if (s.law == tcss::scenario::ScenarioLaw::kOff)
    o.control.response = tcss::firmware::DangerResponse::kNone;
  if (s.law == tcss::scenario::ScenarioLaw::kStopOnly)
    o.control.response = tcss::firmware::DangerResponse::kStopOnly;
  return o;
}

struct Frame {
  std::int64_t t_ns;
  int bus;
  tcss::hal::CanFrame f;
};

std::vector<Frame> read_log(const std::string& path, bool inputs_only) {
  tcss::hal::CandumpReader reader;
  if (!reader.open(path)) die(reader.error());
  std::vector<Frame> v;
  tcss::hal::CandumpRecord r;
  for (;;) {
    const tcss::hal::ReadResult res = reader.next(r);
    if (res == tcss::hal::ReadResult::kError) die(reader.error());
    if (res == tcss::hal::ReadResult::kEnd) break;
    const int bus = r.iface == "sensor"       ? 0
                    : r.iface == "controller" ? 1
                    : r.iface == "axes"       ? 2
                                              : -1;
    if (bus < 0) die(path + ": unexpected interface " + std::string(r.iface));
    if (inputs_only &&
        tcss::firmware::classify_replay_frame(bus, r.frame) != tcss::firmware::FrameRole::kInput)
      continue;
    v.push_back({r.t_log_ns, bus, r.frame});
  }
  return v;
}

void write_line(std::FILE* out, std::int64_t t_ns, int bus, const tcss::hal::CanFrame& f) {
  static const char* const kIface[] = {"sensor", "controller", "axes"};
  char line[tcss::hal::kCandumpMaxLineLen + 1];
  const std::size_t n = tcss::hal::format_candump_line(t_ns, kIface[bus], f, line, sizeof line);
  if (n == 0 || std::fwrite(line, 1, n, out) != n) die("cannot write a log line");
}

struct Built {
  std::string path;
  std::uint64_t repetitions = 0;
  double unit_s = 0.0;
  bool unit_identical = false;  ///< the scenario's own frames.log replays identically
};

/// The one-hour log, built once (see the file comment).
const Built& hour_log() {
  static const Built built = [] {
    Built out;
    const char* env = std::getenv("TCSS_SCENARIO_BENCH_LOG");
    out.path = env != nullptr ? env : "/tmp/tcss-scenario-replay-bench-1h.log";
    const std::string done = out.path + ".complete";
    const tcss::scenario::Scenario& s = default_scenario();
    char dir_tmpl[] = "/tmp/tcss-scenario-bench-XXXXXX";
    if (::mkdtemp(dir_tmpl) == nullptr) die("cannot create a temporary directory");
    const std::string dir = dir_tmpl;
    std::fprintf(stderr, "scenario_replay_bench: running %s in lockstep into %s ...\n",
                 s.file.c_str(), dir.c_str());
    tcss::scenario::RunSummary sum;
    try {
      sum = tcss::scenario::run_lockstep(s, dir);
    } catch (const std::exception& e) {
      die(e.what());
    }
    const std::string unit_log = dir + "/frames.log";
    // The unit itself: its recorded outputs come out again (tests/scripts/replay_scenario_test.sh).
    ReplayReport unit;
    std::string err;
    out.unit_identical = tcss::firmware::replay_lockstep(unit_log, scenario_options(s), unit,
                                                         err) == tcss::firmware::kReplayIdentical;
    const std::vector<Frame> in = read_log(unit_log, true);
    if (in.empty()) die(unit_log + ": no input frames");
    // The scenario firmware's tick grid: its first output against the first input.
    std::int64_t grid_offset_ns = 0;
    for (const Frame& fr : read_log(unit_log, false)) {
      if (tcss::firmware::classify_replay_frame(fr.bus, fr.f) ==
          tcss::firmware::FrameRole::kOutput) {
        grid_offset_ns = ((fr.t_ns - in.front().t_ns) % kPeriodNs + kPeriodNs) % kPeriodNs;
        break;
      }
    }
    // One unit on the tick grid: from the first input to the last, rounded up to whole ticks.
    const std::int64_t t0 = in.front().t_ns;
    const std::int64_t unit_ns = ((in.back().t_ns - t0) / kPeriodNs + 1) * kPeriodNs;
    out.unit_s = static_cast<double>(unit_ns) / 1e9;
    out.repetitions = static_cast<std::uint64_t>((kHourNs + unit_ns - 1) / unit_ns);
    if (exists(done) && exists(out.path)) return out;

    std::fprintf(stderr,
                 "scenario_replay_bench: %zu input frames in %.3f s (%lld ticks, completed %d), "
                 "%llu repetitions into %s ...\n",
                 in.size(), out.unit_s, static_cast<long long>(sum.ticks), sum.completed ? 1 : 0,
                 static_cast<unsigned long long>(out.repetitions), out.path.c_str());
    const std::string inputs = out.path + ".inputs";
    {
      std::FILE* f = std::fopen(inputs.c_str(), "w");
      if (f == nullptr) die("cannot write " + inputs);
      for (std::uint64_t r = 0; r < out.repetitions; ++r) {
        const std::int64_t shift = static_cast<std::int64_t>(r) * unit_ns;
        for (const Frame& fr : in)
          write_line(f, fr.t_ns + shift, fr.bus, fr.f);
      }
      if (std::fclose(f) != 0) die("cannot write " + inputs);
    }
    // The firmware's outputs for the hour, then inputs and outputs merged in time order.
    const std::string produced = out.path + ".outputs";
    ReplayOptions o = scenario_options(s);
    o.outputs_path = produced;
    o.phase = tcss::firmware::ReplayPhase::kOffset;  // the log has no outputs yet
    o.phase_offset_ns = grid_offset_ns;
    ReplayReport rep;
    const int rc = tcss::firmware::replay_lockstep(inputs, o, rep, err);
    if (rc == tcss::firmware::kReplayBadInput) die(err);
    {
      tcss::hal::CandumpReader a, p;
      if (!a.open(inputs)) die(a.error());
      if (!p.open(produced)) die(p.error());
      std::FILE* f = std::fopen(out.path.c_str(), "w");
      if (f == nullptr) die("cannot write " + out.path);
      tcss::hal::CandumpRecord ra, rb;
      bool ha = a.next(ra) == tcss::hal::ReadResult::kFrame;
      bool hb = p.next(rb) == tcss::hal::ReadResult::kFrame;
      const auto bus_of = [](std::string_view i) {
        return i == "sensor" ? 0 : i == "controller" ? 1 : 2;
      };
      while (ha || hb) {
        if (ha && (!hb || ra.t_log_ns <= rb.t_log_ns)) {
          write_line(f, ra.t_log_ns, bus_of(ra.iface), ra.frame);
          ha = a.next(ra) == tcss::hal::ReadResult::kFrame;
        } else {
          write_line(f, rb.t_log_ns, bus_of(rb.iface), rb.frame);
          hb = p.next(rb) == tcss::hal::ReadResult::kFrame;
        }
      }
      if (std::fclose(f) != 0) die("cannot write " + out.path);
    }
    std::remove(inputs.c_str());
    std::remove(produced.c_str());
    std::ofstream(done) << "ok\n";
    return out;
  }();
  return built;
}

void BM_ReplayScenarioHour(benchmark::State& state) {
  const Built& b = hour_log();
  const ReplayOptions opt = scenario_options(default_scenario());
  ReplayReport rep;
  for (auto _ : state) {
    rep = ReplayReport{};
    std::string err;
    const int rc = tcss::firmware::replay_lockstep(b.path, opt, rep, err);
    if (rc != tcss::firmware::kReplayIdentical) {
      state.SkipWithError(rc == tcss::firmware::kReplayBadInput ? err.c_str()
                                                                : "the hour's outputs differ");
    }
  }
  const double log_s = static_cast<double>(rep.t_last_ns - rep.t_first_ns) / 1e9;
  const double iters = static_cast<double>(state.iterations());
  state.counters["log_s"] = log_s;
  state.counters["wall_s"] = rep.wall_s;
  state.counters["frames"] = static_cast<double>(rep.read.frames);
  state.counters["inputs"] = static_cast<double>(rep.inputs);
  state.counters["sensor_inputs"] = static_cast<double>(rep.inputs_per_bus[0]);
  state.counters["outputs_compared"] = static_cast<double>(rep.recorded_outputs);
  state.counters["ticks"] = static_cast<double>(rep.ticks);
  state.counters["repetitions"] = static_cast<double>(b.repetitions);
  state.counters["unit_s"] = b.unit_s;
  state.counters["unit_identical"] = b.unit_identical ? 1 : 0;
  state.counters["firmware_faults_at_end"] = static_cast<double>(rep.firmware_faults);
  state.counters["x_realtime"] = benchmark::Counter(log_s * iters, benchmark::Counter::kIsRate);
  state.counters["frames_per_s"] =
      benchmark::Counter(static_cast<double>(rep.read.frames) * iters, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ReplayScenarioHour)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();

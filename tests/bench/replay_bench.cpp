// Lockstep replay speed (docs/replay.md): a one-hour log of the default three-process traffic
// (the main computer's set points, the firmware's set points and the axes feedback, 6 frames
// per 4 ms tick, 5.4 M lines, about 0.9 GB) is recorded in lockstep into /tmp once (kept for
// later runs; TCSS_REPLAY_BENCH_LOG overrides the path) and replayed with comparison. The
// counters give the replay rate in log seconds per wall second (target >= 500, i.e. < 8 s for
// the hour). The golden master's one second is replayed too, from memory.
#include <benchmark/benchmark.h>

#include <sys/stat.h>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include "firmware/replay.hpp"
#include "lockstep_recording.hpp"

namespace {

constexpr std::uint64_t kHourTicks = 3600ull * 250;

std::string hour_log() {
  const char* env = std::getenv("TCSS_REPLAY_BENCH_LOG");
  const std::string path = env != nullptr ? env : "/tmp/tcss-replay-bench-1h.log";
  const std::string done = path + ".complete";
  struct stat st {};
  if (::stat(done.c_str(), &st) == 0 && ::stat(path.c_str(), &st) == 0) return path;
  std::fprintf(stderr, "replay_bench: recording a one-hour lockstep log into %s ...\n",
               path.c_str());
  tcss::test::RecordingPlan plan;
  plan.ticks = kHourTicks;
  std::string err;
  if (!tcss::test::record_lockstep_log(path, plan, err)) {
    std::fprintf(stderr, "replay_bench: %s\n", err.c_str());
    std::exit(1);
  }
  std::ofstream(done) << "ok\n";
  return path;
}

void BM_ReplayLockstepHour(benchmark::State& state) {
  const std::string path = hour_log();
  tcss::firmware::ReplayOptions opt;
  tcss::firmware::ReplayReport rep;
  for (auto _ : state) {
    std::string err;
    const int rc = tcss::firmware::replay_lockstep(path, opt, rep, err);
    if (rc != tcss::firmware::kReplayIdentical) state.SkipWithError(err.c_str());
  }
  const double log_s = static_cast<double>(rep.t_last_ns - rep.t_first_ns) / 1e9;
  state.counters["log_s"] = log_s;
  state.counters["lines"] = static_cast<double>(rep.read.lines_read);
  state.counters["x_realtime"] = benchmark::Counter(log_s * static_cast<double>(state.iterations()),
                                                    benchmark::Counter::kIsRate);
  state.counters["frames_per_s"] = benchmark::Counter(
      static_cast<double>(rep.read.frames) * static_cast<double>(state.iterations()),
      benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ReplayLockstepHour)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

void BM_ReplayLockstepGoldenSecond(benchmark::State& state) {
  std::ifstream in(std::string(TCSS_SOURCE_DIR) + "/tests/golden/passthrough_hold.log");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  tcss::firmware::ReplayOptions opt;
  tcss::firmware::ReplayReport rep;
  for (auto _ : state) {
    std::string err;
    if (tcss::firmware::replay_lockstep_text(text, "golden", opt, rep, err) !=
        tcss::firmware::kReplayIdentical) {
      state.SkipWithError("golden replay differs");
    }
  }
  state.counters["x_realtime"] =
      benchmark::Counter(static_cast<double>(rep.t_last_ns - rep.t_first_ns) / 1e9 *
                             static_cast<double>(state.iterations()),
                         benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ReplayLockstepGoldenSecond)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();

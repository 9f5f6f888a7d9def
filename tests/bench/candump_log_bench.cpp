// candump log costs: one line parsed/formatted, reader throughput, the RT-side enqueue.
#include <benchmark/benchmark.h>

#include <string>

#include "hal/candump_log.hpp"
#include "hal/log_writer.hpp"

namespace {

using namespace tcss::hal;

const char* const kClassical = "(1700000000.000123) vcan0 123#DEADBEEF01020304";
const char* const kFd64 =
    "(1700000000.000123) vcan1 1ABCDE00##1"
    "000102030405060708090A0B0C0D0E0F101112131415161718191A1B1C1D1E1F"
    "202122232425262728292A2B2C2D2E2F303132333435363738393A3B3C3D3E3F";

void BM_ParseClassical(benchmark::State& state) {
  CandumpLine out;
  CandumpIssue issue;
  for (auto _ : state) {
    benchmark::DoNotOptimize(parse_candump_line(kClassical, out, issue));
    benchmark::DoNotOptimize(out);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_ParseClassical);

void BM_ParseFd64(benchmark::State& state) {
  CandumpLine out;
  CandumpIssue issue;
  for (auto _ : state) {
    benchmark::DoNotOptimize(parse_candump_line(kFd64, out, issue));
    benchmark::DoNotOptimize(out);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_ParseFd64);

void BM_FormatFd64(benchmark::State& state) {
  CandumpLine parsed;
  CandumpIssue issue;
  (void)parse_candump_line(kFd64, parsed, issue);
  char buf[kCandumpMaxLineLen + 1];
  std::int64_t t = 1'700'000'000'000'000'000;
  for (auto _ : state) {
    t += 1000;
    benchmark::DoNotOptimize(format_candump_line(t, "vcan1", parsed.frame, buf, sizeof buf));
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_FormatFd64);

// Streaming reader over an in-memory log of 100k lines, a mix like a tcss run (FD set points,
// classical feedback).
void BM_ReaderThroughput(benchmark::State& state) {
  std::string text;
  CandumpLine fd;
  CandumpLine cl;
  CandumpIssue issue;
  (void)parse_candump_line(kFd64, fd, issue);
  (void)parse_candump_line(kClassical, cl, issue);
  char buf[kCandumpMaxLineLen + 1];
  std::int64_t t = 1'700'000'000'000'000'000;
  for (int i = 0; i < 100000; ++i) {
    t += 1000;
    const CanFrame& f = (i % 3 == 0) ? cl.frame : fd.frame;
    const std::size_t n =
        format_candump_line(t, (i % 3 == 0) ? "can2" : "can0", f, buf, sizeof buf);
    text.append(buf, n);
  }
  std::int64_t frames = 0;
  for (auto _ : state) {
    CandumpReader reader;
    (void)reader.open_text(text, "bench.log");
    CandumpRecord rec;
    while (reader.next(rec) == ReadResult::kFrame)
      ++frames;
  }
  state.SetItemsProcessed(frames);
  state.SetBytesProcessed(static_cast<std::int64_t>(text.size()) * state.iterations());
}
BENCHMARK(BM_ReaderThroughput)->Unit(benchmark::kMillisecond);

// The RT side: write_from_rt into a ring while the writer thread drains it to /dev/null.
void BM_WriteFromRt(benchmark::State& state) {
  LogWriterOptions o;
  o.path = "/dev/null";
  o.interfaces = {"can0"};
  o.ring_capacity = 8192;
  o.time_base = LogTimeBase::kAsGiven;
  o.report_on_close = false;
  LogWriter w;
  if (!w.open(o)) {
    state.SkipWithError(w.error().c_str());
    return;
  }
  CandumpLine parsed;
  CandumpIssue issue;
  (void)parse_candump_line(kFd64, parsed, issue);
  std::int64_t t = 0;
  for (auto _ : state) {
    t += 1000;
    benchmark::DoNotOptimize(w.write_from_rt(0, parsed.frame, t));
  }
  (void)w.close();
  state.SetItemsProcessed(state.iterations());
  state.counters["lost_fraction"] =
      static_cast<double>(w.frames_lost()) / static_cast<double>(w.frames_offered());
}
BENCHMARK(BM_WriteFromRt);

}  // namespace

BENCHMARK_MAIN();

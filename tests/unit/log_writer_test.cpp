// Off-cycle log writer: round trip through the file, exact loss accounting under pressure,
// merge order across rings, flush on close and on a signal request, no heap on the RT side.
#include "hal/log_writer.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <new>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "hal/candump_log.hpp"

// Heap operations made by the thread that set g_count_here (this binary only).
namespace {
std::atomic<std::uint64_t> g_heap_ops{0};
thread_local bool g_count_here = false;
}  // namespace

void* operator new(std::size_t n) {
  if (g_count_here) g_heap_ops.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept {
  if (p != nullptr && g_count_here) g_heap_ops.fetch_add(1, std::memory_order_relaxed);
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  operator delete(p);
}

namespace tcss::hal {
namespace {

std::string temp_path(const std::string& name) {
  return std::string(TCSS_BINARY_DIR) + "/log_writer_test_" + name;
}

std::string read_all(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::size_t count_lines(const std::string& text) {
  std::size_t n = 0;
  for (char c : text)
    n += c == '\n' ? 1 : 0;
  return n;
}

CanFrame frame_with(std::uint32_t id, std::uint8_t first_byte) {
  CanFrame f;
  f.id = id;
  f.len = 2;
  f.data[0] = first_byte;
  f.data[1] = 0x5A;
  return f;
}

LogWriterOptions base_options(const std::string& path) {
  LogWriterOptions o;
  o.path = path;
  o.interfaces = {"vcan0", "vcan1", "vcan2"};
  o.time_base = LogTimeBase::kAsGiven;
  o.report_on_close = false;
  return o;
}

TEST(LogWriter, GivenRandomFramesOnThreeBusesWhenWrittenAndReadBackThenTheyAreIdentical) {
  const std::uint64_t seed = std::random_device{}();
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::mt19937_64 rng(seed);
  const std::string path = temp_path("roundtrip.log");
  LogWriter w;
  ASSERT_TRUE(w.open(base_options(path))) << w.error();
  struct Sent {
    std::int64_t t_ns;
    std::uint16_t iface;
    CanFrame f;
  };
  static constexpr std::uint8_t kFdLens[] = {0, 1, 5, 8, 12, 16, 20, 24, 32, 48, 64};
  std::vector<Sent> sent;
  std::int64_t t = 1'000'000'000;
  for (int i = 0; i < 3000; ++i) {
    CanFrame f;
    const auto kind = rng() % 5;
    const bool ext = (rng() & 1) != 0;
    f.id = ext ? static_cast<std::uint32_t>(rng() & 0x1FFFFFFF)
               : static_cast<std::uint32_t>(rng() & 0x7FF);
    f.flags = ext ? kFlagExtended : 0;
    if (kind == 0) f.len = static_cast<std::uint8_t>(rng() % 9);
    if (kind == 1) {
      f.flags |= kFlagRtr;
      f.len = static_cast<std::uint8_t>(rng() % 9);
    }
    if (kind == 2 || kind == 3) {
      f.flags |= kFlagFd | ((rng() & 1) != 0 ? kFlagBrs : 0) | ((rng() & 1) != 0 ? kFlagEsi : 0);
      f.len = kFdLens[rng() % std::size(kFdLens)];
    }
    if (kind == 4) {
      f.flags = kFlagError;
      f.id = 0x4 | 0x80;
      f.len = 8;
    }
    if ((f.flags & kFlagRtr) == 0) {
      for (std::size_t k = 0; k < f.len; ++k)
        f.data[k] = static_cast<std::uint8_t>(rng());
    }
    t += 1000 * static_cast<std::int64_t>(1 + rng() % 500);  // whole microseconds, increasing
    const auto iface = static_cast<std::uint16_t>(rng() % 3);
    ASSERT_TRUE(w.write_from_rt(iface, f, t));
    sent.push_back({t, iface, f});
    if (i % 512 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ASSERT_TRUE(w.close());
  EXPECT_EQ(w.frames_written(), sent.size());
  EXPECT_EQ(w.frames_lost(), 0u);

  CandumpLog log;
  std::string error;
  ASSERT_TRUE(load_candump_log(path, log, error)) << error;  // strict, global time order
  ASSERT_EQ(log.frames.size(), sent.size());
  for (std::size_t k = 0; k < sent.size(); ++k) {
    const CandumpLoggedFrame& got = log.frames[k];
    ASSERT_TRUE(got.frame.same_content(sent[k].f)) << "frame " << k;
    ASSERT_EQ(got.t_log_ns, sent[k].t_ns) << "frame " << k;
    ASSERT_EQ(log.interfaces[got.iface_index], base_options(path).interfaces[sent[k].iface]);
  }
  std::remove(path.c_str());
}

TEST(LogWriter, GivenATinyRingAndAStalledConsumerWhenFramesAreOfferedThenDropsAreCountedExactly) {
  const std::string path = temp_path("stalled.log");
  LogWriterOptions o = base_options(path);
  o.ring_capacity = 4;
  o.start_thread = false;  // nobody drains until close(): a stalled consumer
  o.report_on_close = true;
  LogWriter w;
  ASSERT_TRUE(w.open(o)) << w.error();
  int accepted = 0;
  for (int i = 0; i < 10; ++i)
    accepted += w.write_from_rt(0, frame_with(0x100, i), 1000 * i) ? 1 : 0;
  for (int i = 0; i < 3; ++i)
    accepted += w.write_from_rt(1, frame_with(0x200, i), 1000 * i) ? 1 : 0;
  EXPECT_EQ(accepted, 4 + 3);
  EXPECT_EQ(w.frames_offered(), 13u);
  EXPECT_EQ(w.frames_lost_ring_full(), 6u);
  testing::internal::CaptureStderr();
  EXPECT_TRUE(w.close());
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(w.frames_written(), 7u);
  EXPECT_EQ(w.frames_written_on(0), 4u);
  EXPECT_EQ(w.frames_written_on(1), 3u);
  EXPECT_EQ(w.frames_written_on(2), 0u);
  EXPECT_EQ(w.frames_lost_ring_full(LogProducer{0}), 6u);
  EXPECT_EQ(w.frames_lost_ring_full(LogProducer{1}), 0u);
  EXPECT_EQ(w.frames_lost(), 6u);
  EXPECT_EQ(w.frames_written() + w.frames_lost(), w.frames_offered());
  EXPECT_NE(err.find("log: 6 frames lost"), std::string::npos) << err;
  EXPECT_NE(err.find("ring full 6"), std::string::npos) << err;
  EXPECT_EQ(count_lines(read_all(path)), 7u);
  std::remove(path.c_str());
}

TEST(LogWriter, GivenProducersHammeringTinyRingsWhenTheThreadDrainsThenNoFrameIsLostSilently) {
  const std::string path = temp_path("pressure.log");
  LogWriterOptions o = base_options(path);
  o.ring_capacity = 8;
  o.poll_period_ns = 1'000'000;
  LogWriter w;
  ASSERT_TRUE(w.open(o)) << w.error();
  std::vector<std::thread> producers;
  for (std::uint16_t p = 0; p < 3; ++p) {
    producers.emplace_back([&w, p] {
      for (int i = 0; i < 20000; ++i) {
        (void)w.write_from_rt(p, frame_with(0x10 + p, static_cast<std::uint8_t>(i)),
                              static_cast<std::int64_t>(i) * 1000);
      }
    });
  }
  for (auto& t : producers)
    t.join();
  ASSERT_TRUE(w.close());
  EXPECT_EQ(w.frames_offered(), 60000u);
  EXPECT_EQ(w.frames_written() + w.frames_lost(), w.frames_offered());
  EXPECT_GT(w.frames_lost(), 0u);  // 8-slot rings cannot keep up with a busy loop
  EXPECT_EQ(count_lines(read_all(path)), w.frames_written());
  CandumpLog log;
  std::string error;
  CandumpReaderOptions ro;
  ro.time_order = TimeOrder::kPerInterface;  // each ring is in order on its own interface
  ASSERT_TRUE(load_candump_log(path, log, error, ro)) << error;
  EXPECT_EQ(log.frames.size(), w.frames_written());
  std::remove(path.c_str());
}

TEST(LogWriter, GivenRingsFilledOutOfOrderWhenClosedThenTheFileIsMergedInTimeOrder) {
  const std::string path = temp_path("merge.log");
  LogWriterOptions o = base_options(path);
  o.start_thread = false;
  LogWriter w;
  ASSERT_TRUE(w.open(o)) << w.error();
  for (int i = 0; i < 50; ++i)
    ASSERT_TRUE(w.write_from_rt(0, frame_with(0x1, i), 2000 * i));
  for (int i = 0; i < 50; ++i)
    ASSERT_TRUE(w.write_from_rt(1, frame_with(0x2, i), 2000 * i + 1000));
  for (int i = 0; i < 50; ++i)
    ASSERT_TRUE(w.write_from_rt(2, frame_with(0x3, i), 2000 * i));
  EXPECT_EQ(w.pump(), 0u);  // all within the 20 ms reorder window of the newest frame
  ASSERT_TRUE(w.close());
  EXPECT_EQ(w.frames_out_of_order(), 0u);
  CandumpLog log;
  std::string error;
  ASSERT_TRUE(load_candump_log(path, log, error)) << error;
  ASSERT_EQ(log.frames.size(), 150u);
  for (std::size_t k = 0; k < 150; k += 3) {
    EXPECT_EQ(log.frames[k].frame.id, 0x1u);  // equal timestamps keep ring order
    EXPECT_EQ(log.frames[k + 1].frame.id, 0x3u);
    EXPECT_EQ(log.frames[k + 2].frame.id, 0x2u);
  }
  std::remove(path.c_str());
}

TEST(LogWriter, GivenFramesOlderThanTheWindowWhenPumpedThenOnlyTheyAreWritten) {
  const std::string path = temp_path("window.log");
  LogWriterOptions o = base_options(path);
  o.start_thread = false;
  o.reorder_window_ns = 10'000;
  LogWriter w;
  ASSERT_TRUE(w.open(o)) << w.error();
  for (int i = 0; i < 30; ++i)
    ASSERT_TRUE(w.write_from_rt(0, frame_with(0x1, i), 1000 * i));
  EXPECT_EQ(w.pump(), 20u);  // t <= 29000 - 10000
  EXPECT_EQ(w.pump(true), 10u);
  ASSERT_TRUE(w.close());
  std::remove(path.c_str());
}

TEST(LogWriter, GivenAnOpenWriterWhenAFlushIsRequestedFromASignalThenTheFileHoldsEveryFrame) {
  const std::string path = temp_path("signal.log");
  LogWriterOptions o = base_options(path);
  o.flush_period_ns = 3'600'000'000'000;  // only the request can make it flush
  o.reorder_window_ns = 3'600'000'000'000;
  LogWriter w;
  ASSERT_TRUE(w.open(o)) << w.error();
  for (int i = 0; i < 100; ++i)
    ASSERT_TRUE(w.write_from_rt(2, frame_with(0x42, i), 1000 * i));
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_EQ(count_lines(read_all(path)), 0u);  // held in the window and the stdio buffer
  request_log_flush_from_signal();
  std::size_t lines = 0;
  for (int k = 0; k < 200 && lines < 100; ++k) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    lines = count_lines(read_all(path));
  }
  EXPECT_EQ(lines, 100u);
  ASSERT_TRUE(w.close());
  std::remove(path.c_str());
}

TEST(LogWriter, GivenInstalledHandlersWhenSigtermArrivesThenStopIsRequestedAndTheLogFlushed) {
  const std::string path = temp_path("sigterm.log");
  LogWriterOptions o = base_options(path);
  o.flush_period_ns = 3'600'000'000'000;
  o.reorder_window_ns = 3'600'000'000'000;
  LogWriter w;
  ASSERT_TRUE(w.open(o)) << w.error();
  ASSERT_TRUE(install_log_signal_handlers());
  EXPECT_FALSE(log_stop_requested());
  for (int i = 0; i < 10; ++i)
    ASSERT_TRUE(w.write_from_rt(0, frame_with(0x9, i), 1000 * i));
  std::raise(SIGTERM);  // runs the handler; SA_RESETHAND restores the default afterwards
  EXPECT_TRUE(log_stop_requested());
  std::size_t lines = 0;
  for (int k = 0; k < 200 && lines < 10; ++k) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    lines = count_lines(read_all(path));
  }
  EXPECT_EQ(lines, 10u);
  ASSERT_TRUE(w.close());
  std::remove(path.c_str());
}

TEST(LogWriter, GivenBufferedFramesWhenClosedThenTheyAreFlushedAndTheReportIsPrinted) {
  const std::string path = temp_path("close.log");
  LogWriterOptions o = base_options(path);
  o.report_on_close = true;
  o.flush_period_ns = 3'600'000'000'000;
  LogWriter w;
  ASSERT_TRUE(w.open(o)) << w.error();
  for (int i = 0; i < 500; ++i)
    ASSERT_TRUE(w.write_from_rt(1, frame_with(0x7, i), 1000 * i));
  testing::internal::CaptureStderr();
  ASSERT_TRUE(w.close());
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(err, "log: 0 frames lost (500 written to " + path + ")\n");
  EXPECT_EQ(count_lines(read_all(path)), 500u);
  EXPECT_TRUE(w.close());                                   // idempotent
  EXPECT_FALSE(w.write_from_rt(1, frame_with(0x7, 0), 0));  // closed: counted, not queued
  std::remove(path.c_str());
}

TEST(LogWriter, GivenBadIndicesAndUnwritableFramesWhenOfferedThenTheyCountAsLost) {
  const std::string path = temp_path("bad.log");
  LogWriterOptions o = base_options(path);
  o.start_thread = false;
  LogWriter w;
  ASSERT_TRUE(w.open(o)) << w.error();
  EXPECT_FALSE(w.write_from_rt(7, frame_with(0x1, 0), 0));                  // no such interface
  EXPECT_FALSE(w.write_from_rt(LogProducer{9}, 0, frame_with(0x1, 0), 0));  // no such ring
  CanFrame bad_fd = frame_with(0x1, 0);
  bad_fd.flags = kFlagFd;
  bad_fd.len = 13;
  EXPECT_TRUE(w.write_from_rt(0, bad_fd, 0));  // queued, but cannot be written as a line
  EXPECT_TRUE(w.write_from_rt(0, frame_with(0x1, 1), 1000));
  ASSERT_TRUE(w.close());
  EXPECT_EQ(w.frames_offered(), 4u);
  EXPECT_EQ(w.frames_written(), 1u);
  EXPECT_EQ(w.frames_lost(), 3u);
  std::remove(path.c_str());
}

TEST(LogWriter, GivenOneProducerForAllBusesWhenConfiguredSoThenRingZeroCarriesEverything) {
  const std::string path = temp_path("oneproducer.log");
  LogWriterOptions o = base_options(path);
  o.producers = 1;
  o.start_thread = false;
  o.ring_capacity = 4;
  LogWriter w;
  ASSERT_TRUE(w.open(o)) << w.error();
  for (std::uint16_t i = 0; i < 3; ++i)
    EXPECT_TRUE(w.write_from_rt(i, frame_with(0x1, 0), i));
  EXPECT_TRUE(w.write_from_rt(2, frame_with(0x1, 0), 5));
  EXPECT_FALSE(w.write_from_rt(0, frame_with(0x1, 0), 6));  // the single ring is full
  ASSERT_TRUE(w.close());
  EXPECT_EQ(w.frames_written(), 4u);
  EXPECT_EQ(w.frames_lost_ring_full(), 1u);
  std::remove(path.c_str());
}

TEST(LogWriter, GivenMonotonicTimestampsWhenWrittenThenLinesCarryWallClockSeconds) {
  const std::string path = temp_path("realtime.log");
  LogWriterOptions o = base_options(path);
  o.time_base = LogTimeBase::kRealtimeFromMonotonic;
  LogWriter w;
  ASSERT_TRUE(w.open(o)) << w.error();
  timespec mono{};
  clock_gettime(CLOCK_MONOTONIC, &mono);
  const std::int64_t t_mono = mono.tv_sec * 1'000'000'000ll + mono.tv_nsec;
  ASSERT_TRUE(w.write_from_rt(0, frame_with(0x1, 0), t_mono));
  ASSERT_TRUE(w.close());
  timespec real{};
  clock_gettime(CLOCK_REALTIME, &real);
  CandumpLog log;
  std::string error;
  ASSERT_TRUE(load_candump_log(path, log, error)) << error;
  ASSERT_EQ(log.frames.size(), 1u);
  const std::int64_t t_real = real.tv_sec * 1'000'000'000ll + real.tv_nsec;
  EXPECT_LE(log.frames[0].t_log_ns, t_real);
  EXPECT_GT(log.frames[0].t_log_ns, t_real - 5'000'000'000ll);
  std::remove(path.c_str());
}

TEST(LogWriter, GivenBadOptionsWhenOpenedThenASentenceExplainsWhy) {
  LogWriter w;
  LogWriterOptions o = base_options(temp_path("opts.log"));
  o.interfaces = {"vcan0", "has space"};
  EXPECT_FALSE(w.open(o));
  EXPECT_NE(w.error().find("'has space' cannot be logged"), std::string::npos) << w.error();
  o = base_options(temp_path("opts.log"));
  o.ring_capacity = 100;
  EXPECT_FALSE(w.open(o));
  EXPECT_NE(w.error().find("power of two"), std::string::npos) << w.error();
  o = base_options("/nonexistent/dir/x.log");
  EXPECT_FALSE(w.open(o));
  EXPECT_NE(w.error().find("/nonexistent/dir/x.log: cannot create the log file"), std::string::npos)
      << w.error();
  o = base_options(temp_path("opts.log"));
  o.interfaces.clear();
  EXPECT_FALSE(w.open(o));
  EXPECT_FALSE(w.is_open());
}

TEST(LogWriter, GivenAnOpenWriterWhenTheRtSideLogsThenItMakesNoHeapOperation) {
  const std::string path = temp_path("noheap.log");
  LogWriterOptions o = base_options(path);
  o.ring_capacity = 1024;
  LogWriter w;
  ASSERT_TRUE(w.open(o)) << w.error();
  const CanFrame f = frame_with(0x55, 1);
  g_heap_ops.store(0);
  g_count_here = true;
  std::uint64_t queued = 0;
  for (int i = 0; i < 100000; ++i)
    queued += w.write_from_rt(i % 3, f, i) ? 1 : 0;
  g_count_here = false;
  EXPECT_EQ(g_heap_ops.load(), 0u);
  EXPECT_GT(queued, 0u);
  ASSERT_TRUE(w.close());
  EXPECT_EQ(w.frames_written() + w.frames_lost(), 100000u);
  std::remove(path.c_str());
}

}  // namespace
}  // namespace tcss::hal

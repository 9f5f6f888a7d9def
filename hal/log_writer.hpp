// Off-cycle candump log writer (docs/logs.md).
//
// The real-time side calls write_from_rt(), which copies the frame into a fixed-capacity
// single-producer/single-consumer ring and returns at once; it never blocks, never allocates
// and never makes a syscall. A low-priority writer thread (SCHED_OTHER, nice +5, started by
// open()) drains the rings, merges them by timestamp and writes candump -L lines with
// buffered stdio. A full ring loses the frame and counts it; close() (and the destructor)
// drains what is left, flushes, and prints "log: N frames lost (...)" on stderr. Nothing is
// dropped silently: frames_offered() == frames_written() + frames_lost() after close().
//
// Producers: one ring per producer thread. By default there is one ring per interface and the
// three-argument write_from_rt(iface, ...) uses the ring of that interface, so each interface
// must be logged by one thread only. With LogWriterOptions::producers = P, rings are per
// producer and each thread passes its own LogProducer id (a single producer thread may use
// producers = 1 and the three-argument form, which then uses ring 0).
//
// Signals: hal installs no handler by itself. A program's SIGINT/SIGTERM handler calls
// request_log_flush_from_signal() (async-signal-safe); every open writer then drains and
// flushes within one poll period. Or the program calls install_log_signal_handlers() once and
// polls log_stop_requested() in its main loop, then calls close().
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "hal/can_frame.hpp"
#include "hal/candump_log.hpp"

namespace tcss::hal {

namespace detail {

/// One frame on its way to the log file.
struct LogEntry {
  std::int64_t t_ns = 0;
  std::uint16_t iface_index = 0;
  CanFrame frame{};
};

/// Bounded lock-free single-producer/single-consumer ring private to the log writer. Capacity
/// is a power of two chosen at construction (init time). Exactly one thread calls try_push
/// and exactly one other thread calls try_pop. (The project-wide hal/spsc_ring.hpp can replace
/// it; it is kept here so that this file has no dependency on it.)
class LogSpscRing {
 public:
  explicit LogSpscRing(std::size_t capacity_pow2);
  LogSpscRing(const LogSpscRing&) = delete;
  LogSpscRing& operator=(const LogSpscRing&) = delete;

  /// @rt_safe Producer side. False when full.
  [[nodiscard]] bool try_push(const LogEntry& e) noexcept {
    const std::size_t head = head_.load(std::memory_order_relaxed);
    if (head - cached_tail_ == capacity_) {
      cached_tail_ = tail_.load(std::memory_order_acquire);
      if (head - cached_tail_ == capacity_) return false;
    }
    slots_[head & mask_] = e;
    head_.store(head + 1, std::memory_order_release);
    return true;
  }

  /// Consumer side. False when empty.
  [[nodiscard]] bool try_pop(LogEntry& e) noexcept {
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == cached_head_) {
      cached_head_ = head_.load(std::memory_order_acquire);
      if (tail == cached_head_) return false;
    }
    e = slots_[tail & mask_];
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }

  /// Consumer side: frames queued now (more may arrive at once).
  [[nodiscard]] std::size_t size_for_consumer() const noexcept {
    return head_.load(std::memory_order_acquire) - tail_.load(std::memory_order_relaxed);
  }

  [[nodiscard]] std::size_t capacity() const noexcept { return capacity_; }

 private:
  std::size_t capacity_;
  std::size_t mask_;
  std::unique_ptr<LogEntry[]> slots_;
  alignas(64) std::atomic<std::size_t> head_{0};  // written by the producer
  std::size_t cached_tail_ = 0;                   // producer's copy of tail_
  alignas(64) std::atomic<std::size_t> tail_{0};  // written by the consumer
  std::size_t cached_head_ = 0;                   // consumer's copy of head_
};

}  // namespace detail

/// How the t_ns given to write_from_rt() becomes the line's timestamp.
enum class LogTimeBase : std::uint8_t {
  /// t_ns is CLOCK_MONOTONIC (like CanFrame::t_rx_ns); the writer adds the offset
  /// CLOCK_REALTIME - CLOCK_MONOTONIC measured once at open(), so lines carry wall-clock
  /// epoch seconds like candump's, and never jump when the wall clock is stepped.
  kRealtimeFromMonotonic,
  /// t_ns is written as it is (virtual time in lockstep replay, tests): deterministic output.
  kAsGiven,
};

struct LogWriterOptions {
  std::string path;                     ///< created or truncated at open()
  std::vector<std::string> interfaces;  ///< name per iface_index (1..15 chars, no blanks)
  std::size_t ring_capacity = 4096;     ///< frames per ring; a power of two >= 2
  std::size_t producers = 0;            ///< rings; 0 = one ring per interface
  LogTimeBase time_base = LogTimeBase::kRealtimeFromMonotonic;
  /// Frames are held this long (in t_ns) to merge the rings in timestamp order.
  std::int64_t reorder_window_ns = 20'000'000;
  std::int64_t poll_period_ns = 2'000'000;     ///< writer thread sleep when idle
  std::int64_t flush_period_ns = 200'000'000;  ///< fflush at least this often while writing
  bool start_thread = true;                    ///< false: the owner calls pump() itself
  bool report_on_close = true;                 ///< print the "log: N frames lost" line
  bool write_direction = false;                ///< append " R"/" T" (kFlagEcho frames are " T")
};

/// Strong type for a ring index, so it cannot be confused with an interface index.
struct LogProducer {
  std::uint16_t index = 0;
};

class LogWriter {
 public:
  LogWriter() = default;
  ~LogWriter();
  LogWriter(const LogWriter&) = delete;
  LogWriter& operator=(const LogWriter&) = delete;

  /// Init time: checks the options, opens the file, allocates the rings and starts the writer
  /// thread. False with error() = a sentence when anything is wrong. Call it before the
  /// producer threads start logging, and close() after they stopped.
  [[nodiscard]] bool open(const LogWriterOptions& options);
  [[nodiscard]] const std::string& error() const noexcept { return error_; }
  [[nodiscard]] bool is_open() const noexcept { return open_.load(std::memory_order_acquire); }

  /// @rt_safe Logs one frame. With producers = 0 (one ring per interface) it goes through the
  /// ring of `iface_index`; with producers > 0 through ring 0 (a single producer thread).
  /// False when the frame was not queued (ring full, bad index or writer not open); it is then
  /// counted as lost.
  bool write_from_rt(std::uint16_t iface_index, const CanFrame& frame, std::int64_t t_ns) noexcept {
    const std::uint16_t ring = options_.producers == 0 ? iface_index : std::uint16_t{0};
    return write_from_rt(LogProducer{ring}, iface_index, frame, t_ns);
  }

  /// @rt_safe Same through the ring of `producer` (LogWriterOptions::producers > 0).
  bool write_from_rt(LogProducer producer, std::uint16_t iface_index, const CanFrame& frame,
                     std::int64_t t_ns) noexcept;

  /// Non-RT, only when started with start_thread = false: moves the queued frames to the file
  /// (merged in timestamp order; frames younger than the reorder window stay queued unless
  /// `all`). Returns the number of lines written.
  std::size_t pump(bool all = false);

  /// Drains every ring, writes, flushes, stops the thread, closes the file and prints the
  /// report line. Idempotent. False when writing or closing the file failed.
  bool close();

  // Counters: readable from any thread at any time (relaxed), exact after close().
  [[nodiscard]] std::uint64_t frames_offered() const noexcept;
  [[nodiscard]] std::uint64_t frames_written() const noexcept;
  /// Lost = ring full + rejected (bad index, unwritable frame) + I/O errors.
  [[nodiscard]] std::uint64_t frames_lost() const noexcept;
  [[nodiscard]] std::uint64_t frames_lost_ring_full() const noexcept;
  /// Lines written for one interface (0 for an unknown index), e.g. for a per-bus summary. A
  /// failed fflush corrects only the totals, not these.
  [[nodiscard]] std::uint64_t frames_written_on(std::uint16_t iface_index) const noexcept;
  /// Frames one ring could not take (per producer; with producers = 0, per interface).
  [[nodiscard]] std::uint64_t frames_lost_ring_full(LogProducer producer) const noexcept;
  [[nodiscard]] std::uint64_t frames_out_of_order() const noexcept {
    return out_of_order_.load(std::memory_order_relaxed);
  }
  [[nodiscard]] std::int64_t realtime_offset_ns() const noexcept { return offset_ns_; }

 private:
  struct alignas(64) ProducerCounters {
    std::atomic<std::uint64_t> offered{0};
    std::atomic<std::uint64_t> lost_full{0};
  };
  struct Pending {
    std::int64_t t_ns;
    std::uint32_t ring;
    std::uint64_t seq;  ///< position in its ring: equal timestamps keep ring, then FIFO order
    detail::LogEntry entry;
  };

  void thread_main();
  /// Pops up to one ring capacity from each ring into the reorder heap and writes what is
  /// older than the window (everything when `all`). Returns lines handled.
  std::size_t drain(bool all, std::size_t* popped_out);
  void emit(const detail::LogEntry& e);
  void flush_file();
  /// Drains everything and flushes when request_log_flush_from_signal() was called.
  bool service_flush_request();

  LogWriterOptions options_{};
  std::string error_;
  std::atomic<bool> open_{false};  // release in open(), acquire on the RT side
  std::FILE* file_ = nullptr;
  std::vector<char> file_buf_;
  std::vector<std::unique_ptr<detail::LogSpscRing>> rings_;
  std::unique_ptr<ProducerCounters[]> counters_;
  std::unique_ptr<std::atomic<std::uint64_t>[]> written_per_iface_;
  std::size_t ring_count_ = 0;
  std::vector<Pending> heap_;  // reserved at open(); min-heap on (t_ns, ring, seq)
  std::size_t heap_cap_ = 0;
  std::vector<std::uint64_t> ring_seq_;  // frames popped per ring
  std::int64_t max_t_seen_ = 0;
  std::int64_t last_written_t_ = 0;
  bool have_written_ = false;
  std::int64_t offset_ns_ = 0;
  std::int64_t last_flush_mono_ns_ = 0;
  std::int64_t last_pop_mono_ns_ = 0;
  std::uint64_t written_since_flush_ = 0;
  std::uint32_t seen_flush_generation_ = 0;
  std::atomic<std::uint64_t> rejected_{0};
  std::atomic<std::uint64_t> written_{0};
  std::atomic<std::uint64_t> lost_invalid_{0};
  std::atomic<std::uint64_t> lost_io_{0};
  std::atomic<std::uint64_t> out_of_order_{0};
  std::atomic<bool> stop_{false};
  std::thread thread_;
  bool io_failed_ = false;
};

/// Async-signal-safe: asks every open LogWriter to drain and flush its file soon (within its
/// poll period). Call it from the program's SIGINT/SIGTERM handler.
void request_log_flush_from_signal() noexcept;

/// Optional: installs SIGINT and SIGTERM handlers (SA_RESETHAND: a second signal kills) that
/// call request_log_flush_from_signal() and set the flag log_stop_requested() returns. For
/// programs without their own signal handling. False when sigaction fails.
[[nodiscard]] bool install_log_signal_handlers() noexcept;

/// True once a handler installed by install_log_signal_handlers() ran.
[[nodiscard]] bool log_stop_requested() noexcept;

}  // namespace tcss::hal

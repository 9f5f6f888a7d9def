// Off-cycle candump log writer; see log_writer.hpp and docs/logs.md.
#include "hal/log_writer.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <csignal>
#include <cstring>
#include <ctime>
#include <system_error>

namespace tcss::hal {
namespace {

std::atomic<std::uint32_t> g_flush_generation{0};
volatile std::sig_atomic_t g_stop_requested = 0;
static_assert(std::atomic<std::uint32_t>::is_always_lock_free,
              "the signal-safe flush request needs a lock-free atomic");

void on_stop_signal(int /*signo*/) {
  request_log_flush_from_signal();
  g_stop_requested = 1;
}

std::int64_t clock_ns(clockid_t id) noexcept {
  timespec ts{};
  clock_gettime(id, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

bool is_pow2(std::size_t v) noexcept {
  return v >= 2 && (v & (v - 1)) == 0;
}

// Min-heap order on (t_ns, ring, seq) for std::push_heap/pop_heap (which build max-heaps). The
// tie-break does not depend on when the rings were drained, so a log written in virtual time
// is the same whatever the drain schedule.
struct LaterFirst {
  template <class P>
  bool operator()(const P& a, const P& b) const noexcept {
    if (a.t_ns != b.t_ns) return a.t_ns > b.t_ns;
    if (a.ring != b.ring) return a.ring > b.ring;
    return a.seq > b.seq;
  }
};

constexpr std::size_t kMaxRingCapacity = std::size_t{1} << 20;
constexpr std::size_t kMaxProducers = 64;
constexpr std::size_t kFileBufferBytes = std::size_t{1} << 20;

}  // namespace

void request_log_flush_from_signal() noexcept {
  g_flush_generation.fetch_add(1, std::memory_order_release);
}

bool install_log_signal_handlers() noexcept {
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESETHAND;  // a second SIGINT/SIGTERM takes the default action
  return sigaction(SIGINT, &sa, nullptr) == 0 && sigaction(SIGTERM, &sa, nullptr) == 0;
}

bool log_stop_requested() noexcept {
  return g_stop_requested != 0;
}

namespace detail {

LogSpscRing::LogSpscRing(std::size_t capacity_pow2)
    : capacity_(capacity_pow2),
      mask_(capacity_pow2 - 1),
      slots_(std::make_unique<LogEntry[]>(capacity_pow2)) {}

}  // namespace detail

LogWriter::~LogWriter() {
  close();
}

bool LogWriter::open(const LogWriterOptions& options) {
  if (open_.load()) {
    error_ = "the log writer is already open on " + options_.path + "; close it first";
    return false;
  }
  error_.clear();
  if (options.path.empty()) {
    error_ = "no log file path was given";
    return false;
  }
  if (options.interfaces.empty() || options.interfaces.size() > 0xFFFF) {
    error_ = "the log needs between 1 and 65535 interface names";
    return false;
  }
  for (const std::string& name : options.interfaces) {
    if (!candump_iface_name_ok(name)) {
      error_ = "interface name '" + name +
               "' cannot be logged: use 1 to 15 printable characters without blanks, '#', '(' "
               "or ')'";
      return false;
    }
  }
  if (!is_pow2(options.ring_capacity) || options.ring_capacity > kMaxRingCapacity) {
    error_ = "ring_capacity " + std::to_string(options.ring_capacity) +
             " must be a power of two between 2 and 1048576";
    return false;
  }
  const std::size_t rings = options.producers == 0 ? options.interfaces.size() : options.producers;
  if (rings > kMaxProducers) {
    error_ = "at most 64 rings are supported, not " + std::to_string(rings) +
             " (set producers when logging more than 64 interfaces)";
    return false;
  }
  if (options.reorder_window_ns < 0 || options.poll_period_ns <= 0 || options.flush_period_ns < 0) {
    error_ = "reorder_window_ns and flush_period_ns must be >= 0 and poll_period_ns > 0";
    return false;
  }

  std::FILE* f = std::fopen(options.path.c_str(), "w");
  if (f == nullptr) {
    error_ = options.path + ": cannot create the log file: " + std::strerror(errno);
    return false;
  }
  options_ = options;
  file_ = f;
  file_buf_.assign(kFileBufferBytes, '\0');
  std::setvbuf(file_, file_buf_.data(), _IOFBF, file_buf_.size());

  ring_count_ = rings;
  rings_.clear();
  for (std::size_t k = 0; k < ring_count_; ++k) {
    rings_.push_back(std::make_unique<detail::LogSpscRing>(options.ring_capacity));
  }
  counters_ = std::make_unique<ProducerCounters[]>(ring_count_);
  written_per_iface_ = std::make_unique<std::atomic<std::uint64_t>[]>(options.interfaces.size());
  heap_cap_ = std::min<std::size_t>(2 * ring_count_ * options.ring_capacity, kMaxRingCapacity);
  heap_.clear();
  heap_.reserve(heap_cap_);
  ring_seq_.assign(ring_count_, 0);
  max_t_seen_ = 0;
  last_written_t_ = 0;
  have_written_ = false;
  io_failed_ = false;
  written_since_flush_ = 0;
  rejected_.store(0);
  written_.store(0);
  lost_invalid_.store(0);
  lost_io_.store(0);
  out_of_order_.store(0);
  stop_.store(false);

  // CLOCK_REALTIME - CLOCK_MONOTONIC, the realtime sample bracketed by two monotonic ones.
  const std::int64_t m0 = clock_ns(CLOCK_MONOTONIC);
  const std::int64_t r = clock_ns(CLOCK_REALTIME);
  const std::int64_t m1 = clock_ns(CLOCK_MONOTONIC);
  offset_ns_ = r - (m0 + (m1 - m0) / 2);

  const std::int64_t now = clock_ns(CLOCK_MONOTONIC);
  last_flush_mono_ns_ = now;
  last_pop_mono_ns_ = now;
  seen_flush_generation_ = g_flush_generation.load(std::memory_order_acquire);
  open_.store(true, std::memory_order_release);
  if (options.start_thread) {
    try {
      thread_ = std::thread([this] { thread_main(); });
    } catch (const std::system_error& e) {
      error_ = std::string("cannot start the log writer thread: ") + e.what();
      open_.store(false);
      std::fclose(file_);
      file_ = nullptr;
      return false;
    }
  }
  return true;
}

bool LogWriter::write_from_rt(LogProducer producer, std::uint16_t iface_index,
                              const CanFrame& frame, std::int64_t t_ns) noexcept {
  if (!open_.load(std::memory_order_acquire) || producer.index >= ring_count_ ||
      iface_index >= options_.interfaces.size()) {
    rejected_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  ProducerCounters& c = counters_[producer.index];
  // Each counter has one writer (this producer): a plain load/store pair is enough.
  c.offered.store(c.offered.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  detail::LogEntry e;
  e.t_ns = t_ns;
  e.iface_index = iface_index;
  e.frame = frame;
  if (!rings_[producer.index]->try_push(e)) {
    c.lost_full.store(c.lost_full.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
    return false;
  }
  return true;
}

void LogWriter::emit(const detail::LogEntry& e) {
  const std::int64_t t =
      options_.time_base == LogTimeBase::kRealtimeFromMonotonic ? e.t_ns + offset_ns_ : e.t_ns;
  char line[kCandumpMaxLineLen + 1];
  const LogDirection dir = !options_.write_direction          ? LogDirection::kNone
                           : (e.frame.flags & kFlagEcho) != 0 ? LogDirection::kTx
                                                              : LogDirection::kRx;
  const std::size_t len = format_candump_line(t, options_.interfaces[e.iface_index], e.frame, line,
                                              sizeof line, 0, dir);
  if (len == 0) {
    lost_invalid_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  if (have_written_ && t < last_written_t_) {
    out_of_order_.fetch_add(1, std::memory_order_relaxed);
  } else {
    last_written_t_ = t;
    have_written_ = true;
  }
  if (io_failed_ || std::fwrite(line, 1, len, file_) != len) {
    io_failed_ = true;
    lost_io_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  ++written_since_flush_;
  written_.fetch_add(1, std::memory_order_relaxed);
  written_per_iface_[e.iface_index].fetch_add(1, std::memory_order_relaxed);
}

std::size_t LogWriter::drain(bool all, std::size_t* popped_out) {
  std::size_t popped = 0;
  std::size_t lines = 0;
  detail::LogEntry e;
  const LaterFirst later;
  // Snapshot every ring's fill level first and pop only that much: every frame of this pass
  // was queued before the snapshot, so a frame queued later (by a producer whose timestamps
  // follow its queueing order) cannot be older than the ones this pass writes. At most one
  // ring's worth per pass, so a busy producer cannot starve the others.
  std::array<std::size_t, kMaxProducers> take{};
  for (std::size_t r = 0; r < ring_count_; ++r)
    take[r] = rings_[r]->size_for_consumer();
  for (std::size_t r = 0; r < ring_count_; ++r) {
    detail::LogSpscRing& ring = *rings_[r];
    for (std::size_t k = 0; k < take[r] && ring.try_pop(e); ++k) {
      if (heap_.size() == heap_cap_) {  // hold no more than heap_cap_: emit the oldest
        std::pop_heap(heap_.begin(), heap_.end(), later);
        emit(heap_.back().entry);
        heap_.pop_back();
        ++lines;
      }
      max_t_seen_ = std::max(max_t_seen_, e.t_ns);
      heap_.push_back(Pending{e.t_ns, static_cast<std::uint32_t>(r), ring_seq_[r]++, e});
      std::push_heap(heap_.begin(), heap_.end(), later);
      ++popped;
    }
  }
  const std::int64_t watermark = max_t_seen_ - options_.reorder_window_ns;
  while (!heap_.empty() && (all || heap_.front().t_ns <= watermark)) {
    std::pop_heap(heap_.begin(), heap_.end(), later);
    emit(heap_.back().entry);
    heap_.pop_back();
    ++lines;
  }
  if (popped_out != nullptr) *popped_out = popped;
  return lines;
}

void LogWriter::flush_file() {
  if (file_ == nullptr) return;
  if (std::fflush(file_) != 0) {
    // The lines buffered since the last good flush may not have reached the file.
    written_.fetch_sub(written_since_flush_, std::memory_order_relaxed);
    lost_io_.fetch_add(written_since_flush_, std::memory_order_relaxed);
    io_failed_ = true;
  }
  written_since_flush_ = 0;
  last_flush_mono_ns_ = clock_ns(CLOCK_MONOTONIC);
}

bool LogWriter::service_flush_request() {
  const std::uint32_t gen = g_flush_generation.load(std::memory_order_acquire);
  if (gen == seen_flush_generation_) return false;
  seen_flush_generation_ = gen;
  // A few passes at most: producers may still be running and must not keep us here.
  std::size_t popped = 0;
  for (int pass = 0; pass < 4; ++pass) {
    drain(true, &popped);
    if (popped == 0) break;
  }
  flush_file();
  if (file_ != nullptr) fdatasync(fileno(file_));
  return true;
}

void LogWriter::thread_main() {
  // Off the cycle path: never inherit a real-time policy from the thread that opened us.
  sched_param sp{};
  sp.sched_priority = 0;
  pthread_setschedparam(pthread_self(), SCHED_OTHER, &sp);
  setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), 5);
  pthread_setname_np(pthread_self(), "tcss-log");

  const timespec idle{static_cast<time_t>(options_.poll_period_ns / 1'000'000'000),
                      static_cast<long>(options_.poll_period_ns % 1'000'000'000)};
  while (!stop_.load(std::memory_order_acquire)) {
    if (service_flush_request()) continue;
    std::size_t popped = 0;
    drain(false, &popped);
    const std::int64_t now = clock_ns(CLOCK_MONOTONIC);
    if (popped != 0) {
      last_pop_mono_ns_ = now;
    } else if (!heap_.empty() && now - last_pop_mono_ns_ >= options_.reorder_window_ns) {
      drain(true, nullptr);  // traffic paused: nothing older can still arrive in the window
    }
    if (written_since_flush_ != 0 && now - last_flush_mono_ns_ >= options_.flush_period_ns) {
      flush_file();
    }
    if (popped == 0) {
      clock_nanosleep(CLOCK_MONOTONIC, 0, &idle, nullptr);
    }
  }
}

std::size_t LogWriter::pump(bool all) {
  if (!open_.load() || thread_.joinable()) return 0;
  const std::uint64_t before = written_.load(std::memory_order_relaxed);
  service_flush_request();
  drain(all, nullptr);
  return static_cast<std::size_t>(written_.load(std::memory_order_relaxed) - before);
}

bool LogWriter::close() {
  if (!open_.load()) return !io_failed_;
  open_.store(false, std::memory_order_release);  // later write_from_rt calls are rejected
  if (thread_.joinable()) {
    stop_.store(true, std::memory_order_release);
    thread_.join();
  }
  std::size_t popped = 0;
  do {
    drain(true, &popped);
  } while (popped != 0);
  flush_file();
  if (std::fclose(file_) != 0) io_failed_ = true;
  file_ = nullptr;
  if (options_.report_on_close) {
    const unsigned long long lost = frames_lost();
    if (lost == 0 && !io_failed_) {
      std::fprintf(stderr, "log: 0 frames lost (%llu written to %s)\n",
                   static_cast<unsigned long long>(frames_written()), options_.path.c_str());
    } else {
      std::fprintf(stderr,
                   "log: %llu frames lost (%llu written to %s; ring full %llu, rejected %llu, "
                   "unwritable %llu, write errors %llu)\n",
                   lost, static_cast<unsigned long long>(frames_written()), options_.path.c_str(),
                   static_cast<unsigned long long>(frames_lost_ring_full()),
                   static_cast<unsigned long long>(rejected_.load()),
                   static_cast<unsigned long long>(lost_invalid_.load()),
                   static_cast<unsigned long long>(lost_io_.load()));
    }
  }
  return !io_failed_;
}

std::uint64_t LogWriter::frames_offered() const noexcept {
  std::uint64_t n = rejected_.load(std::memory_order_relaxed);
  for (std::size_t k = 0; k < ring_count_; ++k) {
    n += counters_[k].offered.load(std::memory_order_relaxed);
  }
  return n;
}

std::uint64_t LogWriter::frames_written() const noexcept {
  return written_.load(std::memory_order_relaxed);
}

std::uint64_t LogWriter::frames_lost_ring_full() const noexcept {
  std::uint64_t n = 0;
  for (std::size_t k = 0; k < ring_count_; ++k) {
    n += counters_[k].lost_full.load(std::memory_order_relaxed);
  }
  return n;
}

std::uint64_t LogWriter::frames_written_on(std::uint16_t iface_index) const noexcept {
  if (!written_per_iface_ || iface_index >= options_.interfaces.size()) return 0;
  return written_per_iface_[iface_index].load(std::memory_order_relaxed);
}

std::uint64_t LogWriter::frames_lost_ring_full(LogProducer producer) const noexcept {
  if (producer.index >= ring_count_) return 0;
  return counters_[producer.index].lost_full.load(std::memory_order_relaxed);
}

std::uint64_t LogWriter::frames_lost() const noexcept {
  return frames_lost_ring_full() + rejected_.load(std::memory_order_relaxed) +
         lost_invalid_.load(std::memory_order_relaxed) + lost_io_.load(std::memory_order_relaxed);
}

}  // namespace tcss::hal

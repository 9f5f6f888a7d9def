// Clocks: the monotonic clock the firmware runs on, and a fake clock for tests. Times are
// int64 nanoseconds on CLOCK_MONOTONIC (or the fake clock's own timeline).
#pragma once

#include <atomic>
#include <cstdint>

namespace tcss::hal {

inline constexpr std::int64_t kNsPerUs = 1'000;
inline constexpr std::int64_t kNsPerMs = 1'000'000;
inline constexpr std::int64_t kNsPerS = 1'000'000'000;

class Clock {
 public:
  virtual ~Clock() = default;
  /// @rt_safe Current time in ns.
  [[nodiscard]] virtual std::int64_t now_ns() const noexcept = 0;
  /// @rt_safe Sleeps until the absolute time t_ns (returns at once if it has passed).
  /// Returns the time at wake-up.
  virtual std::int64_t sleep_until_ns(std::int64_t t_ns) noexcept = 0;
};

/// CLOCK_MONOTONIC; sleeps with clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME).
class MonotonicClock final : public Clock {
 public:
  [[nodiscard]] std::int64_t now_ns() const noexcept override;
  std::int64_t sleep_until_ns(std::int64_t t_ns) noexcept override;
};

/// @rt_safe CLOCK_MONOTONIC now, without a Clock object.
[[nodiscard]] std::int64_t monotonic_now_ns() noexcept;
/// @rt_safe CPU time the calling thread has used (CLOCK_THREAD_CPUTIME_ID; a system call of
/// about 0.2–0.5 µs, not a vDSO read): for per-phase timing of the cycle when enabled.
[[nodiscard]] std::int64_t thread_cpu_now_ns() noexcept;
/// @rt_safe CLOCK_REALTIME now (for log time stamps only; never for control).
[[nodiscard]] std::int64_t realtime_now_ns() noexcept;

/// A clock that moves only when told. sleep_until_ns() jumps to the target plus an optional
/// injected lateness, so tests can script late wake-ups.
class FakeClock final : public Clock {
 public:
  explicit FakeClock(std::int64_t start_ns = 0) noexcept : now_(start_ns) {}
  [[nodiscard]] std::int64_t now_ns() const noexcept override {
    return now_.load(std::memory_order_relaxed);
  }
  std::int64_t sleep_until_ns(std::int64_t t_ns) noexcept override {
    std::int64_t now = now_.load(std::memory_order_relaxed);
    if (t_ns > now) now = t_ns;
    now += next_lateness_ns_;
    next_lateness_ns_ = 0;
    now_.store(now, std::memory_order_relaxed);
    ++sleeps_;
    return now;
  }
  void set_ns(std::int64_t t_ns) noexcept { now_.store(t_ns, std::memory_order_relaxed); }
  void advance_ns(std::int64_t dt_ns) noexcept { now_.fetch_add(dt_ns, std::memory_order_relaxed); }
  /// The next sleep_until_ns() wakes this much later than asked.
  void inject_lateness_ns(std::int64_t late_ns) noexcept { next_lateness_ns_ = late_ns; }
  [[nodiscard]] std::uint64_t sleeps() const noexcept { return sleeps_; }

 private:
  std::atomic<std::int64_t> now_;
  std::int64_t next_lateness_ns_ = 0;
  std::uint64_t sleeps_ = 0;
};

}  // namespace tcss::hal

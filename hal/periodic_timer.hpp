// PeriodicTimer: the 4 ms heartbeat. Tick k is due at t0 + k·period (logical time). The timer
// sleeps with absolute deadlines (Clock::sleep_until_ns → clock_nanosleep TIMER_ABSTIME), so
// a late wake-up never shifts later ticks.
//
// Late wake-ups (docs/timing.md): a wake-up later than the tick's due time is counted; when
// the timer wakes a whole period or more late, the missed ticks are run at once, back to back,
// each with its own logical time (catch-up), so the control law still advances in 4 ms steps
// and every input stays assigned to its own tick. At most max_catch_up ticks are caught up in
// a row; beyond that the timer jumps to the current tick and counts the ticks it skipped.
#pragma once

#include <cstdint>

#include "hal/clock.hpp"

namespace tcss::hal {

struct TickInfo {
  std::uint64_t index = 0;           ///< logical tick number k
  std::int64_t t_due_ns = 0;         ///< t0 + k·period
  std::int64_t t_wake_ns = 0;        ///< when the timer returned
  std::int64_t latency_ns = 0;       ///< t_wake - t_due (≥ 0)
  bool catch_up = false;             ///< run without sleeping to make up for a late wake-up
  std::uint32_t skipped_before = 0;  ///< ticks skipped just before this one
};

struct TimerStats {
  std::uint64_t ticks = 0;
  std::uint64_t late_wakeups = 0;    ///< wake-ups later than late_threshold_ns
  std::uint64_t catch_up_ticks = 0;  ///< ticks run back to back after a late wake-up
  std::uint64_t skipped_ticks = 0;   ///< ticks never run (beyond max_catch_up)
  std::int64_t max_latency_ns = 0;
};

class PeriodicTimer {
 public:
  PeriodicTimer(Clock& clock, std::int64_t period_ns, std::int64_t late_threshold_ns,
                std::uint32_t max_catch_up) noexcept
      : clock_(clock),
        period_ns_(period_ns),
        late_threshold_ns_(late_threshold_ns),
        max_catch_up_(max_catch_up) {}

  /// Sets tick 0 due at t0_ns. Call once before the first wait_next().
  void start(std::int64_t t0_ns) noexcept {
    t0_ns_ = t0_ns;
    next_index_ = 0;
  }

  /// @rt_safe Blocks (absolute sleep) until the next tick is due and describes it.
  TickInfo wait_next() noexcept;

  [[nodiscard]] const TimerStats& stats() const noexcept { return stats_; }
  [[nodiscard]] std::int64_t period_ns() const noexcept { return period_ns_; }
  [[nodiscard]] std::int64_t t0_ns() const noexcept { return t0_ns_; }
  [[nodiscard]] std::int64_t due_ns(std::uint64_t index) const noexcept {
    return t0_ns_ + static_cast<std::int64_t>(index) * period_ns_;
  }

 private:
  Clock& clock_;
  std::int64_t period_ns_;
  std::int64_t late_threshold_ns_;
  std::uint32_t max_catch_up_;
  std::int64_t t0_ns_ = 0;
  std::uint64_t next_index_ = 0;
  std::uint32_t catch_up_run_ = 0;
  TimerStats stats_{};
};

}  // namespace tcss::hal

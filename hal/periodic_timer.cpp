#include "hal/periodic_timer.hpp"

namespace tcss::hal {

TickInfo PeriodicTimer::wait_next() noexcept {
  TickInfo info{};
  std::int64_t due = due_ns(next_index_);
  std::int64_t now = clock_.now_ns();
  if (now < due) {
    now = clock_.sleep_until_ns(due);
    catch_up_run_ = 0;
  } else if (now >= due + period_ns_) {
    // At least one whole period behind: this tick runs without sleeping.
    if (catch_up_run_ >= max_catch_up_) {
      // Too far behind to catch up: jump to the tick that is due now.
      const auto behind = static_cast<std::uint64_t>((now - t0_ns_) / period_ns_);
      info.skipped_before = static_cast<std::uint32_t>(behind - next_index_);
      stats_.skipped_ticks += info.skipped_before;
      next_index_ = behind;
      due = due_ns(next_index_);
      catch_up_run_ = 0;
    } else {
      info.catch_up = true;
      ++catch_up_run_;
      ++stats_.catch_up_ticks;
    }
  } else {
    catch_up_run_ = 0;
  }
  info.index = next_index_;
  info.t_due_ns = due;
  info.t_wake_ns = now;
  info.latency_ns = now > due ? now - due : 0;
  if (info.latency_ns > late_threshold_ns_) ++stats_.late_wakeups;
  if (info.latency_ns > stats_.max_latency_ns) stats_.max_latency_ns = info.latency_ns;
  ++stats_.ticks;
  ++next_index_;
  return info;
}

}  // namespace tcss::hal

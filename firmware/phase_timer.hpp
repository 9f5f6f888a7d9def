// PhaseTimer: per-phase timing of one control tick for telemetry. Marks the end of each phase
// of the fixed phase order and stores the wall time (the cycle's clock) and, when asked, the
// control thread's CPU time spent since the previous mark. Lives on the stack of run_tick().
#pragma once

#include <cstdint>

#include "firmware/telemetry.hpp"
#include "hal/clock.hpp"

namespace tcss::firmware {

class PhaseTimer {
 public:
  /// @rt_safe Starts timing now; results go to `out` (cleared here).
  PhaseTimer(const hal::Clock& clock, bool cpu_time, PhaseTimes& out) noexcept
      : clock_(clock), cpu_(cpu_time), out_(out) {
    out_ = PhaseTimes{};
    t_wall_ = clock_.now_ns();
    if (cpu_) t_cpu_ = hal::thread_cpu_now_ns();
  }

  /// @rt_safe Ends phase `p`, which began at the previous mark (or at construction).
  void mark(TickPhase p) noexcept {
    const std::int64_t w = clock_.now_ns();
    out_.wall_ns[p] = clamp(w - t_wall_);
    t_wall_ = w;
    if (cpu_) {
      const std::int64_t c = hal::thread_cpu_now_ns();
      out_.cpu_ns[p] = clamp(c - t_cpu_);
      t_cpu_ = c;
    }
  }

 private:
  static std::int32_t clamp(std::int64_t ns) noexcept {
    return ns < 0 ? 0 : (ns > INT32_MAX ? INT32_MAX : static_cast<std::int32_t>(ns));
  }
  const hal::Clock& clock_;
  bool cpu_;
  PhaseTimes& out_;
  std::int64_t t_wall_ = 0;
  std::int64_t t_cpu_ = 0;
};

}  // namespace tcss::firmware

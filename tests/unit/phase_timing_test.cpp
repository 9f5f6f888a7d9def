// Per-phase timing of the control tick (firmware/phase_timer.hpp, CycleRecord::phases).
#include <gtest/gtest.h>

#include <memory>

#include "alloc_counter.hpp"
#include "firmware/control_cycle.hpp"
#include "firmware/phase_timer.hpp"
#include "hal/memory_can_bus.hpp"
#include "sim/emulated_main_computer.hpp"

namespace {

using namespace tcss;

/// A clock that moves 250 ns at every reading, so that every phase takes measurable time.
class SteppingClock final : public hal::Clock {
 public:
  [[nodiscard]] std::int64_t now_ns() const noexcept override { return t_ += 250; }
  std::int64_t sleep_until_ns(std::int64_t t) noexcept override { return t_ = t; }

 private:
  mutable std::int64_t t_ = 1'000'000'000;
};

TEST(PhaseTimer, EachMarkStoresTheTimeSinceThePreviousOne) {
  hal::FakeClock clock(5'000);
  firmware::PhaseTimes out;
  out.wall_ns.fill(77);
  firmware::PhaseTimer t(clock, false, out);
  EXPECT_EQ(out.wall_ns[firmware::kPhaseInputs], 0) << "cleared at the start";
  clock.advance_ns(1'200);
  t.mark(firmware::kPhaseInputs);
  clock.advance_ns(300);
  t.mark(firmware::kPhaseLinks);
  t.mark(firmware::kPhaseSupervise);
  clock.advance_ns(40'000);
  t.mark(firmware::kPhaseSetpoints);
  EXPECT_EQ(out.wall_ns[firmware::kPhaseInputs], 1'200);
  EXPECT_EQ(out.wall_ns[firmware::kPhaseLinks], 300);
  EXPECT_EQ(out.wall_ns[firmware::kPhaseSupervise], 0);
  EXPECT_EQ(out.wall_ns[firmware::kPhaseSetpoints], 40'000);
  for (auto c : out.cpu_ns)
    EXPECT_EQ(c, 0) << "no CPU time unless asked";
}

TEST(PhaseTimer, CpuTimeIsTheThreadsOwn) {
  hal::FakeClock clock;
  firmware::PhaseTimes out;
  firmware::PhaseTimer t(clock, true, out);
  volatile double x = 0;
  for (int i = 0; i < 2'000'000; ++i)
    x = x + 1e-9 * i;
  t.mark(firmware::kPhaseInputs);
  t.mark(firmware::kPhaseLinks);
  EXPECT_GT(out.cpu_ns[firmware::kPhaseInputs], 0) << "2 M additions take CPU time";
  EXPECT_LT(out.cpu_ns[firmware::kPhaseLinks], out.cpu_ns[firmware::kPhaseInputs]);
  EXPECT_EQ(out.wall_ns[firmware::kPhaseInputs], 0) << "a fake clock does not move";
}

TEST(PhaseTimer, EveryPhaseOfARealTickIsTimedWithoutHeap) {
  // GIVEN the cycle on a clock that moves at every reading, with CPU timing on, fed by the
  // emulated main computer WHEN 1000 ticks run THEN every phase has wall time, the phases of
  // a tick lie within its span, and no heap operation happens.
  SteppingClock clock;
  hal::MemoryCanHub controller("controller", clock);
  hal::MemoryCanHub axes("axes", clock);
  hal::MemoryCanBus* fw_ctl = controller.attach();
  hal::MemoryCanBus* mc = controller.attach();
  hal::MemoryCanBus* fw_axes = axes.attach();
  auto rings = std::make_unique<std::array<firmware::RxRing, 3>>();
  auto telemetry = std::make_unique<firmware::TelemetryRing>();
  firmware::CycleConfig cfg;
  cfg.phase_cpu_time = true;
  cfg.controller_timeouts.stale_after_ns = cfg.controller_timeouts.lost_after_ns = 1'000'000'000;
  auto cycle = std::make_unique<firmware::ControlCycle>(
      cfg, std::array<firmware::RxRing*, 3>{&(*rings)[0], &(*rings)[1], &(*rings)[2]}, *fw_axes,
      *telemetry, nullptr);
  sim::EmulatedMainComputer main_computer(sim::default_trajectory());
  const std::size_t allocs = test::alloc_count();
  for (std::uint32_t k = 0; k < 1'000; ++k) {
    main_computer.step(k, k * 0.004, *mc);
    hal::CanFrame f;
    while (fw_ctl->try_receive(f) == hal::IoResult::kOk)
      (void)(*rings)[1].try_push(f);
    hal::TickInfo tick;
    tick.index = k;
    tick.t_wake_ns = tick.t_due_ns = clock.now_ns();
    cycle->run_tick(tick, clock);
    firmware::CycleRecord r;
    while (telemetry->try_pop(r)) {
    }
    const firmware::PhaseTimes& p = cycle->last_record().phases;
    std::int64_t sum = 0;
    for (int ph = 0; ph < firmware::kTickPhases; ++ph) {
      ASSERT_GE(p.wall_ns[static_cast<std::size_t>(ph)], 250) << firmware::tick_phase_name(ph);
      ASSERT_GE(p.cpu_ns[static_cast<std::size_t>(ph)], 0);
      sum += p.wall_ns[static_cast<std::size_t>(ph)];
    }
    // The phases start after the wake-up and the last ends after the execution time's end.
    ASSERT_GE(sum, cycle->last_record().exec_ns - 250);
    ASSERT_EQ(cycle->last_record().setpoints_forwarded, 2);
  }
  EXPECT_EQ(test::alloc_count() - allocs, 0u);
}

TEST(PhaseTimer, PhaseNamesFollowThePhaseOrder) {
  EXPECT_STREQ(firmware::tick_phase_name(firmware::kPhaseInputs), "inputs");
  EXPECT_STREQ(firmware::tick_phase_name(firmware::kPhaseTelemetry), "telemetry");
  EXPECT_STREQ(firmware::tick_phase_name(firmware::kTickPhases), "unknown");
}

}  // namespace

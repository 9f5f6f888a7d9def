// The 4 ms timer on the fake clock: absolute deadlines, late wake-ups counted, logical time
// kept by catching up, and skipping (counted) when too far behind.
#include "hal/periodic_timer.hpp"

#include <gtest/gtest.h>

namespace {

using tcss::hal::FakeClock;
using tcss::hal::PeriodicTimer;
using tcss::hal::TickInfo;

constexpr std::int64_t kP = 4'000'000;

TEST(PeriodicTimer, GivenPunctualWakeupsThenTicksAtMultiplesOfThePeriod) {
  FakeClock clock(0);
  PeriodicTimer t(clock, kP, 500'000, 3);
  t.start(kP);
  for (std::uint64_t k = 0; k < 100; ++k) {
    const TickInfo i = t.wait_next();
    EXPECT_EQ(i.index, k);
    EXPECT_EQ(i.t_due_ns, static_cast<std::int64_t>(k + 1) * kP);
    EXPECT_EQ(i.latency_ns, 0);
    EXPECT_FALSE(i.catch_up);
  }
  EXPECT_EQ(t.stats().late_wakeups, 0u);
}

TEST(PeriodicTimer, GivenALateWakeupWithinAPeriodThenCountedAndNextDeadlineUnchanged) {
  FakeClock clock(0);
  PeriodicTimer t(clock, kP, 500'000, 3);
  t.start(kP);
  clock.inject_lateness_ns(1'500'000);
  TickInfo i = t.wait_next();
  EXPECT_EQ(i.latency_ns, 1'500'000);
  EXPECT_EQ(t.stats().late_wakeups, 1u);
  i = t.wait_next();
  EXPECT_EQ(i.t_due_ns, 2 * kP);  // absolute: no drift from the late tick
  EXPECT_EQ(i.latency_ns, 0);
}

TEST(PeriodicTimer, GivenAWakeupTwoPeriodsLateThenMissedTicksRunBackToBack) {
  FakeClock clock(0);
  PeriodicTimer t(clock, kP, 500'000, 3);
  t.start(kP);
  clock.inject_lateness_ns(2 * kP + 100'000);  // wakes at 3P + 0.1 ms
  TickInfo i0 = t.wait_next();
  EXPECT_EQ(i0.index, 0u);
  EXPECT_FALSE(i0.catch_up);
  const std::uint64_t sleeps = clock.sleeps();
  TickInfo i1 = t.wait_next();  // due 2P: behind by more than a period → no sleep
  EXPECT_EQ(i1.index, 1u);
  EXPECT_TRUE(i1.catch_up);
  TickInfo i2 = t.wait_next();  // due 3P, now 3P+0.1ms: late but less than a period
  EXPECT_EQ(i2.index, 2u);
  EXPECT_EQ(i2.t_due_ns, 3 * kP);
  EXPECT_EQ(clock.sleeps(), sleeps);
  TickInfo i3 = t.wait_next();
  EXPECT_EQ(i3.index, 3u);
  EXPECT_EQ(i3.latency_ns, 0);
  EXPECT_EQ(t.stats().catch_up_ticks, 1u);
  EXPECT_EQ(t.stats().skipped_ticks, 0u);
  EXPECT_GE(t.stats().late_wakeups, 2u);
}

TEST(PeriodicTimer, GivenAVeryLongStallThenBoundedCatchUpThenSkipCounted) {
  FakeClock clock(0);
  PeriodicTimer t(clock, kP, 500'000, 3);
  t.start(kP);
  clock.inject_lateness_ns(20 * kP);  // a 80 ms stall
  std::uint64_t last = 0;
  std::uint32_t skipped = 0;
  for (int n = 0; n < 10; ++n) {
    const TickInfo i = t.wait_next();
    skipped += i.skipped_before;
    if (n > 0) {
      EXPECT_EQ(i.index, last + 1 + i.skipped_before);
    }
    last = i.index;
  }
  EXPECT_EQ(t.stats().catch_up_ticks, 3u);
  EXPECT_GT(skipped, 0u);
  EXPECT_EQ(t.stats().skipped_ticks, skipped);
  // Logical time is kept: indices and due times still line up with the period.
  EXPECT_EQ(t.due_ns(last), static_cast<std::int64_t>(last + 1) * kP);
}

}  // namespace

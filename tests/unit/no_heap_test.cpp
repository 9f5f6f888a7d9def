// GIVEN the walking skeleton fully constructed (firmware cycle, emulated peers, in-memory
// buses, fake clock) WHEN it runs 10,000 cycles THEN no heap operation happens at all.
#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "lockstep_rig.hpp"

namespace {

TEST(NoHeap, TenThousandPassThroughCyclesAllocateNothing) {
  auto rig = std::make_unique<tcss::test::LockstepRig>();
  for (int i = 0; i < 50; ++i)
    rig->step();  // warm-up: first frames, state machines settle
  const std::size_t allocs_before = tcss::test::alloc_count();
  const std::size_t frees_before = tcss::test::free_count();
  std::uint64_t forwarded = 0;
  for (int i = 0; i < 10'000; ++i)
    forwarded += rig->step().setpoints_forwarded;
  const std::size_t allocs = tcss::test::alloc_count() - allocs_before;
  const std::size_t frees = tcss::test::free_count() - frees_before;
  EXPECT_EQ(allocs, 0u);
  EXPECT_EQ(frees, 0u);
  // The cycles did real work: both arms' set points forwarded every tick.
  EXPECT_EQ(forwarded, 20'000u);
}

TEST(NoHeap, FaultPathsAllocateNothingEither) {
  auto rig = std::make_unique<tcss::test::LockstepRig>();
  for (int i = 0; i < 50; ++i)
    rig->step();
  const std::size_t before = tcss::test::alloc_count();
  rig->controller_silent = true;  // stale → hold → controller_lost
  for (int i = 0; i < 2'000; ++i)
    rig->step();
  rig->axes_silent = true;
  for (int i = 0; i < 2'000; ++i)
    rig->step();
  EXPECT_EQ(tcss::test::alloc_count() - before, 0u);
  EXPECT_NE(rig->cycle.last_record().faults, 0u);
}

TEST(NoHeap, CounterSeesAnAllocation) {
  // The counter itself must be able to fail: an allocation is counted.
  const std::size_t before = tcss::test::alloc_count();
  auto* p = new int(3);
  EXPECT_GE(tcss::test::alloc_count() - before, 1u);
  delete p;
}

}  // namespace

// GIVEN the walking skeleton fully constructed (firmware cycle, emulated peers, in-memory
// buses, fake clock) WHEN it runs 10,000 cycles THEN no heap operation happens at all.
#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "lockstep_rig.hpp"
#include "sensing_rig.hpp"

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

TEST(NoHeap, SensingPathCyclesAllocateNothing) {
  // The firmware with its sensor path wired in (boards, reconstruction, filtering, camera
  // skeletons) and a person walking past the arms; a board falls silent half way.
  auto rig = std::make_unique<tcss::test::SensingRig>();
  tcss::sim::PersonScript walker;
  walker.path = {{0.0, Eigen::Vector2d(1.4, 0.2)}, {6.0, Eigen::Vector2d(0.5, 0.2)}};
  rig->people.people.push_back(walker);
  for (int i = 0; i < 50; ++i)
    rig->step();
  tcss::firmware::SkeletonFrame f;
  f.count = 2;
  const std::size_t allocs_before = tcss::test::alloc_count();
  const std::size_t frees_before = tcss::test::free_count();
  std::uint64_t points = 0;
  for (int i = 0; i < 1'500; ++i) {
    if (i == 750) rig->boards->silence_board(1, rig->rig.clock.now_ns(), INT64_MAX);
    if (i % 8 == 0) {
      f.t_sample_ns = rig->rig.clock.now_ns();
      (void)rig->rig.cycle.sensing()->push_skeleton_from_non_rt(f);
    }
    points += rig->step().sensing.obstacle_points;
  }
  EXPECT_EQ(tcss::test::alloc_count() - allocs_before, 0u);
  EXPECT_EQ(tcss::test::free_count() - frees_before, 0u);
  // Real work was done: the walker and the camera gave points, the silent board was lost.
  EXPECT_GT(points, 1'000u);
  EXPECT_NE(rig->rig.cycle.last_record().faults & tcss::firmware::kFaultSensorLost, 0u);
}

TEST(NoHeap, CounterSeesAnAllocation) {
  // The counter itself must be able to fail: an allocation is counted.
  const std::size_t before = tcss::test::alloc_count();
  auto* p = new int(3);
  EXPECT_GE(tcss::test::alloc_count() - before, 1u);
  delete p;
}

}  // namespace

#include "hal/spsc_ring.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <thread>

namespace {

using tcss::hal::SpscRing;

TEST(SpscRing, GivenEmptyRingWhenPoppedThenNothing) {
  SpscRing<int, 4> r;
  int v = 0;
  EXPECT_FALSE(r.try_pop(v));
  EXPECT_EQ(r.front(), nullptr);
  EXPECT_TRUE(r.empty());
}

TEST(SpscRing, GivenPushesWhenPoppedThenFifoOrder) {
  SpscRing<int, 8> r;
  for (int i = 0; i < 5; ++i)
    ASSERT_TRUE(r.try_push(i));
  EXPECT_EQ(r.size(), 5u);
  for (int i = 0; i < 5; ++i) {
    int v = -1;
    ASSERT_TRUE(r.try_pop(v));
    EXPECT_EQ(v, i);
  }
  EXPECT_TRUE(r.empty());
}

TEST(SpscRing, GivenFullRingWhenPushedThenRefusedAndCountedNeverOverwritten) {
  SpscRing<int, 4> r;
  for (int i = 0; i < 4; ++i)
    ASSERT_TRUE(r.try_push(i));
  EXPECT_FALSE(r.try_push(99));
  EXPECT_FALSE(r.try_push(100));
  EXPECT_EQ(r.drops(), 2u);
  int v = -1;
  ASSERT_TRUE(r.try_pop(v));
  EXPECT_EQ(v, 0);  // the oldest element survived
  EXPECT_TRUE(r.try_push(4));
  for (int want = 1; want <= 4; ++want) {
    ASSERT_TRUE(r.try_pop(v));
    EXPECT_EQ(v, want);
  }
}

TEST(SpscRing, FrontPeeksWithoutRemoving) {
  SpscRing<int, 4> r;
  ASSERT_TRUE(r.try_push(7));
  ASSERT_NE(r.front(), nullptr);
  EXPECT_EQ(*r.front(), 7);
  EXPECT_EQ(r.size(), 1u);
  r.pop();
  EXPECT_TRUE(r.empty());
}

TEST(SpscRing, WrapsAroundManyTimes) {
  SpscRing<std::uint64_t, 4> r;
  for (std::uint64_t i = 0; i < 1000; ++i) {
    ASSERT_TRUE(r.try_push(i));
    std::uint64_t v = 0;
    ASSERT_TRUE(r.try_pop(v));
    ASSERT_EQ(v, i);
  }
}

// Two threads: every pushed value arrives once, in order; pushes refused while full are
// counted exactly. Runs under ThreadSanitizer in `make tsan`.
TEST(SpscRing, ConcurrentProducerConsumerLosesNothingUncounted) {
  struct Msg {
    std::uint64_t seq;
    std::uint64_t check;
  };
  static SpscRing<Msg, 64> ring;
  constexpr std::uint64_t kN = 200'000;
  std::uint64_t accepted = 0;
  std::thread producer([&] {
    for (std::uint64_t i = 0; i < kN; ++i) {
      if (ring.try_push(Msg{i, ~i})) ++accepted;
    }
  });
  std::uint64_t received = 0;
  std::uint64_t last = 0;
  bool ordered = true;
  bool intact = true;
  bool done = false;
  while (!done) {
    Msg m{};
    if (ring.try_pop(m)) {
      if (received > 0 && m.seq <= last) ordered = false;
      if (m.check != ~m.seq) intact = false;
      last = m.seq;
      ++received;
    } else if (received + ring.drops() == kN) {
      done = true;
    }
  }
  producer.join();
  Msg m{};
  while (ring.try_pop(m))
    ++received;
  EXPECT_TRUE(ordered);
  EXPECT_TRUE(intact);
  EXPECT_EQ(received, accepted);
  EXPECT_EQ(received + ring.drops(), kN);
}

}  // namespace

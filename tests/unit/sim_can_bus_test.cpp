// The sim transport must behave like CAN_RAW: every other node receives every frame in one
// order, no echo unless asked, filters, FD frames, timestamps, overflow counted; and it works
// across processes.
#include "hal/sim_can_bus.hpp"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <string>
#include <thread>

#include "hal/clock.hpp"

namespace {

using namespace tcss::hal;

std::string unique_bus() {
  static int n = 0;
  return std::string("t") + std::to_string(::getpid()) + "-" + std::to_string(n++);
}

CanFrame make(std::uint32_t id, std::uint8_t len, bool fd, std::uint8_t fill) {
  CanFrame f;
  f.id = id;
  f.len = len;
  f.flags = fd ? kFlagFd : 0;
  for (int i = 0; i < len; ++i)
    f.data[i] = static_cast<std::uint8_t>(fill + i);
  return f;
}

struct BusFixture : ::testing::Test {
  void SetUp() override { name = unique_bus(); }
  void TearDown() override { SimCanBus::unlink(name); }
  std::string name;
};

using SimBus = BusFixture;

TEST_F(SimBus, GivenThreeNodesWhenOneSendsThenTheOthersReceiveAndTheSenderDoesNot) {
  SimCanBus a, b, c;
  ASSERT_TRUE(a.open(name, {})) << a.error();
  ASSERT_TRUE(b.open(name, {})) << b.error();
  ASSERT_TRUE(c.open(name, {})) << c.error();
  const std::int64_t t0 = monotonic_now_ns();
  ASSERT_EQ(a.try_send(make(0x123, 4, false, 1)), IoResult::kOk);
  ASSERT_EQ(a.try_send(make(0x124, 64, true, 9)), IoResult::kOk);
  for (SimCanBus* rx : {&b, &c}) {
    CanFrame f;
    ASSERT_EQ(rx->try_receive(f), IoResult::kOk);
    EXPECT_EQ(f.id, 0x123u);
    EXPECT_EQ(f.len, 4);
    EXPECT_EQ(f.data[3], 4);
    EXPECT_GE(f.t_rx_ns, t0);
    EXPECT_LE(f.t_rx_ns, monotonic_now_ns());
    ASSERT_EQ(rx->try_receive(f), IoResult::kOk);
    EXPECT_TRUE(f.is_fd());
    EXPECT_EQ(f.len, 64);
    EXPECT_EQ(f.data[63], 9 + 63);
    EXPECT_EQ(rx->try_receive(f), IoResult::kEmpty);
  }
  CanFrame f;
  EXPECT_EQ(a.try_receive(f), IoResult::kEmpty);  // no echo by default
  EXPECT_EQ(a.stats().tx_frames, 2u);
  EXPECT_EQ(b.stats().rx_frames, 2u);
}

TEST_F(SimBus, GivenReceiveOwnThenTheSenderGetsItsFrameMarkedAsEcho) {
  CanBusOptions own;
  own.receive_own = true;
  SimCanBus a;
  ASSERT_TRUE(a.open(name, own));
  ASSERT_EQ(a.try_send(make(0x10, 1, false, 0)), IoResult::kOk);
  CanFrame f;
  ASSERT_EQ(a.try_receive(f), IoResult::kOk);
  EXPECT_NE(f.flags & kFlagEcho, 0);
}

TEST_F(SimBus, FiltersPassOnlyMatchingIdsAndClassicNodesSkipFdFrames) {
  CanBusOptions flt;
  flt.filter_count = 1;
  flt.filters[0] = {0x100, 0x7F0, false, true};
  CanBusOptions classic;
  classic.fd = false;
  SimCanBus tx, rx, cl;
  ASSERT_TRUE(tx.open(name, {}));
  ASSERT_TRUE(rx.open(name, flt));
  ASSERT_TRUE(cl.open(name, classic));
  for (std::uint32_t id : {0x0FFu, 0x100u, 0x10Fu, 0x110u}) {
    ASSERT_EQ(tx.try_send(make(id, 2, false, 0)), IoResult::kOk);
  }
  ASSERT_EQ(tx.try_send(make(0x101, 12, true, 0)), IoResult::kOk);
  CanFrame f;
  std::uint32_t got[8];
  int n = 0;
  while (rx.try_receive(f) == IoResult::kOk)
    got[n++] = f.id;
  ASSERT_EQ(n, 3);
  EXPECT_EQ(got[0], 0x100u);
  EXPECT_EQ(got[1], 0x10Fu);
  EXPECT_EQ(got[2], 0x101u);
  EXPECT_EQ(rx.stats().filtered_out, 2u);
  n = 0;
  while (cl.try_receive(f) == IoResult::kOk)
    ++n;
  EXPECT_EQ(n, 4);  // the FD frame is not delivered to a classical node
}

TEST_F(SimBus, RejectsInvalidLengthsAndNames) {
  SimCanBus a;
  EXPECT_FALSE(a.open("bad/name", {}));
  EXPECT_NE(a.error().find("invalid"), std::string::npos);
  ASSERT_TRUE(a.open(name, {}));
  EXPECT_EQ(a.try_send(make(1, 9, false, 0)), IoResult::kError);
  EXPECT_EQ(a.try_send(make(1, 13, true, 0)), IoResult::kError);
  EXPECT_EQ(a.stats().tx_errors, 2u);
}

TEST_F(SimBus, GivenASlowReaderWhenLappedThenLossIsCountedNotSilent) {
  SimCanBus tx, rx;
  ASSERT_TRUE(tx.open(name, {}));
  ASSERT_TRUE(rx.open(name, {}));
  const std::size_t n = SimCanBus::kSlots + 100;
  for (std::size_t i = 0; i < n; ++i) {
    ASSERT_EQ(tx.try_send(make(static_cast<std::uint32_t>(i & 0x7FF), 1, false, 0)), IoResult::kOk);
  }
  std::uint64_t got = 0;
  CanFrame f;
  while (rx.try_receive(f) == IoResult::kOk)
    ++got;
  EXPECT_GT(rx.stats().rx_overflows, 0u);
  EXPECT_EQ(got + rx.stats().rx_overflows, n);
}

TEST_F(SimBus, WaitForFrameWakesOnSendAndTimesOut) {
  SimCanBus tx, rx;
  ASSERT_TRUE(tx.open(name, {}));
  ASSERT_TRUE(rx.open(name, {}));
  EXPECT_FALSE(rx.wait_for_frame(2'000'000));
  std::thread sender([&] {
    ::usleep(20'000);
    (void)tx.try_send(make(0x42, 1, false, 0));
  });
  bool woke = false;
  for (int i = 0; i < 100 && !woke; ++i)
    woke = rx.wait_for_frame(100'000'000);
  sender.join();
  EXPECT_TRUE(woke);
  CanFrame f;
  EXPECT_EQ(rx.try_receive(f), IoResult::kOk);
}

TEST_F(SimBus, TwoProcessesShareABusInOrderWithoutLoss) {
  SimCanBus rx;
  ASSERT_TRUE(rx.open(name, {}));
  constexpr int kN = 3000;
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    SimCanBus tx;
    if (!tx.open(name, {})) ::_exit(10);
    for (int i = 0; i < kN; ++i) {
      CanFrame f = make(0x200, 8, false, 0);
      f.data[0] = static_cast<std::uint8_t>(i);
      f.data[1] = static_cast<std::uint8_t>(i >> 8);
      if (tx.try_send(f) != IoResult::kOk) ::_exit(11);
      if (i % 500 == 0) ::usleep(1000);
    }
    ::_exit(0);
  }
  int got = 0;
  bool ordered = true;
  const std::int64_t deadline = monotonic_now_ns() + 10'000'000'000;
  while (got < kN && monotonic_now_ns() < deadline) {
    CanFrame f;
    if (rx.try_receive(f) == IoResult::kOk) {
      if ((f.data[0] | (f.data[1] << 8)) != got) ordered = false;
      ++got;
    } else {
      (void)rx.wait_for_frame(10'000'000);
    }
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  EXPECT_EQ(got, kN);
  EXPECT_TRUE(ordered);
  EXPECT_EQ(rx.stats().rx_overflows, 0u);
}

}  // namespace

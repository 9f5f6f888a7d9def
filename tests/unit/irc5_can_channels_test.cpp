// The IRC5 side transport over an in-memory controller bus, against tcss's ControllerLink and
// ProtocolServer with fake skill ports: requests go out as frames, answers come back, for
// activation, transition, polling and deactivation of both arms; stale answers, frames that
// do not encode and a full bus.
#include "sim/irc5_can_channels.hpp"

#include <gtest/gtest.h>

#include <cstring>

#include "drivers/controller/controller_link.hpp"
#include "firmware/protocol_server.hpp"
#include "hal/clock.hpp"
#include "hal/memory_can_bus.hpp"

namespace {

using namespace tcss;
namespace pc = drivers::controller;

constexpr std::int64_t kTickNs = 4'000'000;

class FakePort final : public firmware::SkillPort {
 public:
  void activate(const control::SelectionVectors&) noexcept override {
    csm = control::CsmState::kExecuting;
  }
  bool transition(const control::SelectionVectors&) noexcept override { return allow; }
  void deactivate() noexcept override { csm = control::CsmState::kIdle; }
  control::CsmState state() const noexcept override { return csm; }
  bool suspend_request() const noexcept override { return suspend; }
  bool blocking_returns_active() const noexcept override { return returns; }
  void set_path_stopped(bool s) noexcept override { stopped = s; }
  control::CsmState csm = control::CsmState::kIdle;
  bool allow = true, suspend = false, returns = false, stopped = false;
};

hal::CanBusOptions tcss_options() {
  hal::CanBusOptions o;
  o.filter_count = 1;
  o.filters[0].id = pc::kFilterId;
  o.filters[0].mask = pc::kFilterMask;
  return o;
}

struct Bench {
  hal::FakeClock clock{0};
  hal::MemoryCanHub hub{"vcan1", clock};
  hal::MemoryCanBus* irc5_bus = hub.attach(sim::Irc5CanChannels::bus_options());
  hal::MemoryCanBus* tcss_bus = hub.attach(tcss_options());
  sim::Irc5CanChannels irc5{*irc5_bus};
  pc::ControllerLink link;
  FakePort left, right;
  firmware::ProtocolServer server{left, right};
  std::uint64_t answers_sent = 0;

  /// One tcss tick: read the bus, step the server, send the answers.
  void tcss_tick() {
    clock.advance_ns(kTickNs);
    hal::CanFrame f;
    while (tcss_bus->try_receive(f) == hal::IoResult::kOk)
      (void)link.on_frame(f);
    std::array<pc::ProtocolMessage, pc::ProtocolRx::kMaxPerTick> answers;
    const int n = server.step(clock.now_ns(), link.protocol().requests(), link.protocol().pending(),
                              answers.data(), static_cast<int>(answers.size()));
    for (int i = 0; i < n; ++i) {
      hal::CanFrame out;
      ASSERT_TRUE(link.protocol().make_answer(answers[i], out));
      ASSERT_EQ(tcss_bus->try_send(out), hal::IoResult::kOk);
      ++answers_sent;
    }
    link.protocol().clear_tick();
  }

  /// The routine of Fig. 4.5: send, wait 20 ms (5 ticks), receive.
  sim::ChannelAnswer exchange(int arm, sim::ChannelInstruction in, const char* s1 = "",
                              std::int32_t value6 = 0) {
    sim::ChannelMessage m;
    m.instruction = in;
    m.value[sim::kValue6] = value6;
    std::strncpy(m.string1.data(), s1, m.string1.size() - 1);
    EXPECT_TRUE(irc5.arm(arm).send(m, clock.now_ns()));
    for (int k = 0; k < 5; ++k)
      tcss_tick();
    return irc5.arm(arm).receive(clock.now_ns());
  }
};

int v5(const sim::ChannelAnswer& a) {
  return a.value[sim::kValue5];
}
sim::ChannelStatus st(const sim::ChannelAnswer& a) {
  return static_cast<sim::ChannelStatus>(a.value[sim::kValue6]);
}

TEST(Irc5CanChannels, WholeTaskOfBothArmsOverTheBus) {
  Bench b;
  using I = sim::ChannelInstruction;
  // Activation of both arms (Fig. 4.6).
  sim::ChannelAnswer a = b.exchange(0, I::kActivate, "222111");
  ASSERT_TRUE(a.received);
  EXPECT_EQ(a.instruction, I::kActivate);
  EXPECT_EQ(v5(a), 1);
  EXPECT_EQ(st(a), sim::ChannelStatus::kOk);
  EXPECT_STREQ(a.string1.data(), "222111");
  a = b.exchange(1, I::kActivate, "333222");
  EXPECT_EQ(v5(a), 1);
  EXPECT_EQ(b.server.state(1), firmware::ProtocolState::kActive);
  // Transition of the left arm (Fig. 4.7): pending while returns run, then done.
  b.left.returns = true;
  a = b.exchange(0, I::kTransition, "222331");
  EXPECT_EQ(st(a), sim::ChannelStatus::kPending);
  EXPECT_EQ(v5(a), 0);
  b.left.returns = false;
  a = b.exchange(0, I::kTransition, "222331");
  EXPECT_EQ(v5(a), 1);
  EXPECT_STREQ(a.string1.data(), "222331");
  // Refused transition at high danger, on the right arm.
  b.right.allow = false;
  a = b.exchange(1, I::kTransition, "111111");
  EXPECT_EQ(st(a), sim::ChannelStatus::kRefused);
  // Polling (Fig. 4.8) with the path state in value6.
  b.right.suspend = true;
  a = b.exchange(1, I::kPoll, "", static_cast<std::int32_t>(sim::PollPhase::kRunning));
  EXPECT_EQ(v5(a), 1);
  a = b.exchange(1, I::kPoll, "", static_cast<std::int32_t>(sim::PollPhase::kStopped));
  EXPECT_EQ(v5(a), 1);
  EXPECT_TRUE(b.right.stopped);
  b.right.suspend = false;
  a = b.exchange(1, I::kPoll, "", static_cast<std::int32_t>(sim::PollPhase::kStopped));
  EXPECT_EQ(v5(a), 0);
  EXPECT_EQ(v5(b.exchange(0, I::kPoll)), 0);
  // Deactivation (Fig. 4.9): pending, then done.
  a = b.exchange(0, I::kDeactivate);
  EXPECT_EQ(st(a), sim::ChannelStatus::kPending);
  a = b.exchange(0, I::kDeactivate);
  EXPECT_EQ(v5(a), 1);
  EXPECT_EQ(b.server.state(0), firmware::ProtocolState::kInactive);
  EXPECT_EQ(b.server.state(1), firmware::ProtocolState::kActive);
  // Every request answered, nothing dropped anywhere.
  EXPECT_EQ(b.irc5.counters().answers, b.answers_sent);
  EXPECT_EQ(b.irc5.counters().requests_sent, b.answers_sent);
  EXPECT_EQ(b.irc5.counters().stale_answers, 0u);
  EXPECT_EQ(b.link.protocol().counters().rx_valid, b.answers_sent);
  EXPECT_EQ(b.link.protocol().counters().counter_errors, 0u);
  EXPECT_EQ(b.server.faults(0) | b.server.faults(1), 0);
}

TEST(Irc5CanChannels, NothingReceivedBeforeTheAnswerArrives) {
  Bench b;
  sim::ChannelMessage m;
  m.instruction = sim::ChannelInstruction::kPoll;
  ASSERT_TRUE(b.irc5.arm(0).send(m, 0));
  EXPECT_FALSE(b.irc5.arm(0).receive(0).received);  // tcss has not ticked yet
  b.tcss_tick();
  const sim::ChannelAnswer a = b.irc5.arm(0).receive(0);
  ASSERT_TRUE(a.received);
  EXPECT_EQ(st(a), sim::ChannelStatus::kRefused);   // poll while inactive
  EXPECT_FALSE(b.irc5.arm(1).receive(0).received);  // the other arm asked nothing
}

TEST(Irc5CanChannels, AnAnswerToAnEarlierRequestIsStale) {
  Bench b;
  sim::ChannelMessage m;
  m.instruction = sim::ChannelInstruction::kPoll;
  ASSERT_TRUE(b.irc5.arm(0).send(m, 0));
  b.tcss_tick();  // the answer to request 0 is now on the bus, unread
  m.instruction = sim::ChannelInstruction::kDeactivate;
  ASSERT_TRUE(b.irc5.arm(0).send(m, 0));  // the routine moved on before reading it
  EXPECT_FALSE(b.irc5.arm(0).receive(0).received);
  EXPECT_EQ(b.irc5.counters().stale_answers, 1u);
  b.tcss_tick();
  const sim::ChannelAnswer a = b.irc5.arm(0).receive(0);
  ASSERT_TRUE(a.received);
  EXPECT_EQ(a.instruction, sim::ChannelInstruction::kDeactivate);
  EXPECT_EQ(v5(a), 1);
}

TEST(Irc5CanChannels, MessagesThatDoNotEncodeOrDoNotFitAreNotSent) {
  Bench b;
  sim::ChannelMessage m;
  m.instruction = sim::ChannelInstruction::kActivate;
  m.string1.fill('2');  // no NUL
  EXPECT_FALSE(b.irc5.arm(0).send(m, 0));
  EXPECT_EQ(b.irc5.counters().encode_errors, 1u);
  m.string1.fill('\0');
  b.irc5_bus->inject_tx_full(1);
  EXPECT_FALSE(b.irc5.arm(0).send(m, 0));
  EXPECT_EQ(b.irc5.counters().send_full, 1u);
  EXPECT_TRUE(b.irc5.arm(0).send(m, 0));
  EXPECT_EQ(b.irc5.counters().requests_sent, 1u);
  b.tcss_tick();
  // An empty constType is malformed, answered as such.
  const sim::ChannelAnswer a = b.irc5.arm(0).receive(0);
  ASSERT_TRUE(a.received);
  EXPECT_EQ(st(a), sim::ChannelStatus::kMalformed);
  EXPECT_EQ(b.link.protocol().counters().counter_errors, 0u);  // unsent frames took no counter
}

TEST(Irc5CanChannels, CorruptAndForeignFramesAreCountedAndDropped) {
  Bench b;
  hal::MemoryCanBus* rogue = b.hub.attach();
  pc::ProtocolMessage m;
  m.arm = 1;
  hal::CanFrame f;
  ASSERT_EQ(pc::encode_answer(m, f), pc::ProtocolCodecStatus::kOk);
  f.data[9] ^= 0x40;
  ASSERT_EQ(rogue->try_send(f), hal::IoResult::kOk);
  b.irc5.pump();
  EXPECT_EQ(b.irc5.counters().bad_frames, 1u);
  // An intact answer nobody asked for is stale.
  ASSERT_EQ(pc::encode_answer(m, f), pc::ProtocolCodecStatus::kOk);
  ASSERT_EQ(rogue->try_send(f), hal::IoResult::kOk);
  b.irc5.pump();
  EXPECT_EQ(b.irc5.counters().stale_answers, 1u);
  // The same frame again is a duplicate.
  ASSERT_EQ(rogue->try_send(f), hal::IoResult::kOk);
  b.irc5.pump();
  EXPECT_EQ(b.irc5.counters().duplicates, 1u);
}

}  // namespace

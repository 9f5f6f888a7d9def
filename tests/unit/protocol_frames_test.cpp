// The protocol frames (Instruction / value / string channels, section 4.2.1): round trips of
// requests and answers, and every malformed input the ControllerLink must count and drop.
#include "drivers/controller/protocol_frames.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <map>
#include <string>

#include "alloc_counter.hpp"
#include "drivers/controller/controller_link.hpp"
#include "drivers/e2e/e2e.hpp"

namespace {

using namespace tcss::drivers::controller;
using tcss::hal::CanFrame;

ProtocolMessage request(std::uint8_t arm, ProtocolInstruction in, const char* s1) {
  ProtocolMessage m;
  m.arm = arm;
  m.instruction = in;
  m.value = {1, -2, 3, -4, 5, 2147483647};
  EXPECT_TRUE(set_protocol_string(m.string1, s1));
  EXPECT_TRUE(set_protocol_string(m.string2, "T_ROB_L"));
  return m;
}

CanFrame encoded(const ProtocolMessage& m) {
  CanFrame f;
  EXPECT_EQ(encode_request(m, f), ProtocolCodecStatus::kOk);
  return f;
}

/// Rewrites the CRC after a test tampered with the payload (so that only the tampered field
/// is wrong).
void reseal(CanFrame& f, std::uint16_t data_id) {
  const std::uint16_t crc = tcss::drivers::e2e_fd_crc(data_id, f.data.data(), f.len);
  f.data[0] = static_cast<std::uint8_t>(crc & 0xFF);
  f.data[1] = static_cast<std::uint8_t>(crc >> 8);
}

TEST(ProtocolFrames, RequestRoundTripBothArms) {
  for (std::uint8_t arm = 0; arm < 2; ++arm) {
    ProtocolMessage m = request(arm, ProtocolInstruction::kTransition, "222331");
    m.counter = 200;
    CanFrame f = encoded(m);
    EXPECT_EQ(f.id, arm == 0 ? kRequestLeftId : kRequestRightId);
    EXPECT_EQ(f.len, 64);
    EXPECT_TRUE(f.is_fd());
    f.t_rx_ns = 12345;
    ProtocolMessage d;
    ASSERT_EQ(decode_request(f, d), ProtocolCodecStatus::kOk);
    EXPECT_EQ(d.arm, arm);
    EXPECT_EQ(d.counter, 200);
    EXPECT_EQ(d.instruction, ProtocolInstruction::kTransition);
    EXPECT_EQ(d.value, m.value);
    EXPECT_STREQ(d.string1.data(), "222331");
    EXPECT_STREQ(d.string2.data(), "T_ROB_L");
    EXPECT_EQ(d.t_rx_ns, 12345);
    // A request is not an answer.
    EXPECT_EQ(decode_answer(f, d), ProtocolCodecStatus::kUnknownId);
  }
}

TEST(ProtocolFrames, AnswerCarriesTheRequestCounter) {
  ProtocolMessage a = request(1, ProtocolInstruction::kPoll, "");
  a.counter = 9;
  a.request_counter = 77;
  CanFrame f;
  ASSERT_EQ(encode_answer(a, f), ProtocolCodecStatus::kOk);
  EXPECT_EQ(f.id, kAnswerRightId);
  ProtocolMessage d;
  ASSERT_EQ(decode_answer(f, d), ProtocolCodecStatus::kOk);
  EXPECT_EQ(d.request_counter, 77);
  EXPECT_EQ(d.counter, 9);
  EXPECT_EQ(d.value, a.value);
  EXPECT_EQ(decode_request(f, d), ProtocolCodecStatus::kUnknownId);
}

TEST(ProtocolFrames, SixteenCharactersFitSeventeenDoNot) {
  std::array<char, kProtocolStringBytes> s{};
  EXPECT_TRUE(set_protocol_string(s, "0123456789abcdef"));
  EXPECT_STREQ(s.data(), "0123456789abcdef");
  EXPECT_FALSE(set_protocol_string(s, "0123456789abcdefX"));
  EXPECT_STREQ(s.data(), "0123456789abcdef");
  ProtocolMessage m = request(0, ProtocolInstruction::kActivate, "0123456789abcdef");
  ProtocolMessage d;
  ASSERT_EQ(decode_request(encoded(m), d), ProtocolCodecStatus::kOk);
  EXPECT_STREQ(d.string1.data(), "0123456789abcdef");
}

TEST(ProtocolFrames, EncoderRefusesWhatTheDecoderWouldDrop) {
  CanFrame f;
  ProtocolMessage m = request(2, ProtocolInstruction::kPoll, "");
  EXPECT_EQ(encode_request(m, f), ProtocolCodecStatus::kArmMismatch);
  m = request(0, static_cast<ProtocolInstruction>(5), "");
  EXPECT_EQ(encode_request(m, f), ProtocolCodecStatus::kUnknownInstruction);
  m = request(0, ProtocolInstruction::kPoll, "");
  m.string2.fill('x');
  EXPECT_EQ(encode_request(m, f), ProtocolCodecStatus::kUnterminatedString);
}

TEST(ProtocolFrames, DecoderRejectsEveryMalformedFrame) {
  const CanFrame good = encoded(request(0, ProtocolInstruction::kActivate, "222111"));
  ProtocolMessage d;
  d.value[0] = 42;  // must survive every failed decode

  CanFrame f = good;
  f.len = 48;
  EXPECT_EQ(decode_request(f, d), ProtocolCodecStatus::kBadLength);
  f = good;
  f.flags = 0;
  EXPECT_EQ(decode_request(f, d), ProtocolCodecStatus::kBadLength);
  f = good;
  f.data[40] ^= 0x10;
  EXPECT_EQ(decode_request(f, d), ProtocolCodecStatus::kBadCrc);
  f = good;
  f.id = kRequestRightId;  // the left arm's frame under the right arm's ID: data ID differs
  EXPECT_EQ(decode_request(f, d), ProtocolCodecStatus::kBadCrc);
  f = good;
  f.data[4] = 1;
  reseal(f, kRequestLeftDataId);
  EXPECT_EQ(decode_request(f, d), ProtocolCodecStatus::kArmMismatch);
  f = good;
  f.data[3] = 9;
  reseal(f, kRequestLeftDataId);
  EXPECT_EQ(decode_request(f, d), ProtocolCodecStatus::kUnknownInstruction);
  f = good;
  std::memset(f.data.data() + kString1Offset, 'A', kProtocolStringBytes);
  reseal(f, kRequestLeftDataId);
  EXPECT_EQ(decode_request(f, d), ProtocolCodecStatus::kUnterminatedString);
  f = good;
  f.data[kString2Offset + 12] = 'z';  // garbage after string2's NUL
  reseal(f, kRequestLeftDataId);
  EXPECT_EQ(decode_request(f, d), ProtocolCodecStatus::kUnterminatedString);
  f = good;
  f.data[5] = 1;
  reseal(f, kRequestLeftDataId);
  EXPECT_EQ(decode_request(f, d), ProtocolCodecStatus::kReserved);
  f = good;
  f.id = 0x112;
  EXPECT_EQ(decode_request(f, d), ProtocolCodecStatus::kUnknownId);
  EXPECT_EQ(d.value[0], 42);
  EXPECT_STRNE(describe(ProtocolCodecStatus::kUnterminatedString), "");
}

TEST(ProtocolFrames, SignalTableMatchesTheEncoder) {
  ProtocolMessage a = request(1, ProtocolInstruction::kDeactivate, "");
  a.counter = 33;
  a.request_counter = 250;
  a.value = {-1, 2, -300000, 4, 1, 3};
  CanFrame f;
  ASSERT_EQ(encode_answer(a, f), ProtocolCodecStatus::kOk);
  auto field = [&](const tcss::drivers::SignalSpec& sp) {
    std::uint64_t v = 0;
    for (int b = 0; b < sp.bits; ++b) {
      const int bit = sp.start_bit + b;
      v |= static_cast<std::uint64_t>((f.data[bit / 8] >> (bit % 8)) & 1u) << b;
    }
    if (sp.is_signed && ((v >> (sp.bits - 1)) & 1u)) v |= ~0ULL << sp.bits;
    return static_cast<std::int64_t>(v);
  };
  std::map<std::string, std::int64_t> by_name;
  for (const auto& sp : kProtocolSignals)
    by_name[sp.name] = field(sp);
  EXPECT_EQ(by_name["Counter"], 33);
  EXPECT_EQ(by_name["Instruction"], 4);
  EXPECT_EQ(by_name["Arm"], 1);
  EXPECT_EQ(by_name["ReqCounter"], 250);
  for (int i = 0; i < 6; ++i)
    EXPECT_EQ(by_name["Value" + std::to_string(i + 1)], a.value[i]);
}

TEST(ProtocolRx, LinkOwnsTheRangeCountsAndDropsBadFrames) {
  ControllerLink link;
  const ProtocolRx& rx = link.protocol();
  std::uint8_t counter = 0;
  auto good = [&](std::uint8_t arm, ProtocolInstruction in) {
    ProtocolMessage m = request(arm, in, "222111");
    m.counter = counter++;
    return encoded(m);
  };
  EXPECT_TRUE(link.on_frame(good(0, ProtocolInstruction::kActivate)));
  EXPECT_EQ(rx.counters().rx_valid, 1u);
  EXPECT_EQ(rx.pending(), 1);

  CanFrame bad = good(0, ProtocolInstruction::kPoll);
  bad.data[10] ^= 1;
  EXPECT_TRUE(link.on_frame(bad));
  EXPECT_EQ(rx.counters().crc_errors, 1u);

  CanFrame unknown = good(0, ProtocolInstruction::kPoll);
  unknown.data[3] = 7;
  reseal(unknown, kRequestLeftDataId);
  EXPECT_TRUE(link.on_frame(unknown));
  EXPECT_EQ(rx.counters().unknown_instruction, 1u);

  CanFrame open_string = good(0, ProtocolInstruction::kPoll);
  std::memset(open_string.data.data() + kString2Offset, 'B', kProtocolStringBytes);
  reseal(open_string, kRequestLeftDataId);
  EXPECT_TRUE(link.on_frame(open_string));
  EXPECT_EQ(rx.counters().unterminated_string, 1u);

  CanFrame shorter = good(0, ProtocolInstruction::kPoll);
  shorter.len = 32;
  EXPECT_TRUE(link.on_frame(shorter));
  EXPECT_EQ(rx.counters().bad_length, 1u);

  CanFrame answer;
  ProtocolMessage a = request(0, ProtocolInstruction::kPoll, "");
  ASSERT_EQ(encode_answer(a, answer), ProtocolCodecStatus::kOk);
  EXPECT_TRUE(link.on_frame(answer));  // in the range, but tcss only sends answers
  EXPECT_EQ(rx.counters().unknown_id, 1u);

  // Counter: four frames above consumed counters 1..4 and were dropped; the next is a jump.
  EXPECT_TRUE(link.on_frame(good(0, ProtocolInstruction::kPoll)));
  EXPECT_EQ(rx.counters().counter_errors, 1u);
  EXPECT_EQ(rx.counters().frames_lost, 4u);
  // A duplicate (same counter again) is dropped.
  --counter;
  EXPECT_TRUE(link.on_frame(good(0, ProtocolInstruction::kPoll)));
  EXPECT_EQ(rx.counters().duplicates, 1u);
  // The right arm has its own counter.
  counter = 0;
  EXPECT_TRUE(link.on_frame(good(1, ProtocolInstruction::kActivate)));
  EXPECT_EQ(rx.counters().rx_valid, 3u);
  ASSERT_EQ(rx.pending(), 3);
  EXPECT_EQ(rx.requests()[2].arm, 1);
  EXPECT_EQ(rx.requests()[1].instruction, ProtocolInstruction::kPoll);

  // Set points still go to the stream; other IDs are not this link's.
  CanFrame other;
  other.id = 0x555;
  EXPECT_FALSE(link.on_frame(other));

  link.protocol().clear_tick();
  EXPECT_EQ(rx.pending(), 0);
  for (int i = 0; i < ProtocolRx::kMaxPerTick + 2; ++i)
    EXPECT_TRUE(link.on_frame(good(1, ProtocolInstruction::kPoll)));
  EXPECT_EQ(rx.pending(), ProtocolRx::kMaxPerTick);
  EXPECT_EQ(rx.counters().queue_overflows, 2u);
}

TEST(ProtocolRx, AnswersGetTheLinksOwnCounterPerArm) {
  ProtocolRx rx;
  ProtocolMessage a = request(1, ProtocolInstruction::kPoll, "");
  a.request_counter = 5;
  CanFrame f;
  for (int k = 0; k < 3; ++k) {
    ASSERT_TRUE(rx.make_answer(a, f));
    ProtocolMessage d;
    ASSERT_EQ(decode_answer(f, d), ProtocolCodecStatus::kOk);
    EXPECT_EQ(d.counter, k);
    EXPECT_EQ(d.request_counter, 5);
  }
  a.arm = 0;
  ASSERT_TRUE(rx.make_answer(a, f));
  EXPECT_EQ(f.data[2], 0);
  a.arm = 3;
  EXPECT_FALSE(rx.make_answer(a, f));
}

TEST(ProtocolRx, ReceiveAndAnswerPathsAllocateNothing) {
  ControllerLink link;
  CanFrame frames[4];
  for (int i = 0; i < 4; ++i) {
    ProtocolMessage m = request(static_cast<std::uint8_t>(i % 2), ProtocolInstruction::kPoll, "");
    m.counter = static_cast<std::uint8_t>(i / 2);
    frames[i] = encoded(m);
  }
  frames[3].data[7] ^= 1;  // one bad frame per round
  CanFrame out;
  ProtocolMessage d;
  const std::size_t before = tcss::test::alloc_count();
  for (int k = 0; k < 2000; ++k) {
    for (const CanFrame& f : frames)
      (void)link.on_frame(f);
    for (int i = 0; i < link.protocol().pending(); ++i)
      (void)link.protocol().make_answer(link.protocol().requests()[i], out);
    (void)decode_answer(out, d);
    link.protocol().clear_tick();
  }
  EXPECT_EQ(tcss::test::alloc_count() - before, 0u);
  EXPECT_GT(link.protocol().counters().crc_errors, 0u);
}

}  // namespace

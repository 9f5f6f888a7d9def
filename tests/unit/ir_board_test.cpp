// Sensor-board frames: round trips, every malformed input counted per board and dropped, and a
// silent board detected within 3 of its periods on the fake clock.
#include "drivers/ir_board/ir_board.hpp"

#include <gtest/gtest.h>

#include "drivers/ir_board/ir_boards_rx.hpp"

namespace {

using namespace tcss::drivers;
using namespace tcss::drivers::ir_board;
using tcss::hal::CanFrame;

constexpr std::int64_t kMs = 1'000'000;

std::array<std::uint8_t, kMaxBoards> layout() {
  std::array<std::uint8_t, kMaxBoards> s{};
  s[0] = 16;
  s[1] = 8;
  return s;
}

CanFrame reading_frame(std::uint8_t board, std::uint8_t counter, std::uint8_t spot, std::uint16_t d,
                       std::int64_t t_ns) {
  ReadingFrame r;
  r.board = board;
  r.counter = counter;
  r.count = 1;
  r.reading[0] = {spot, d};
  CanFrame f;
  EXPECT_EQ(encode_reading(r, f), CodecStatus::kOk);
  f.t_rx_ns = t_ns;
  return f;
}

TEST(IrBoard, ReadingAndStatusRoundTrip) {
  ReadingFrame r;
  r.board = 7;
  r.counter = 15;
  r.status = kStatusSpotFault;
  r.count = 2;
  r.reading[0] = {3, 245};
  r.reading[1] = {12, kTooClose};
  CanFrame f;
  ASSERT_EQ(encode_reading(r, f), CodecStatus::kOk);
  EXPECT_EQ(f.id, 0x307u);
  EXPECT_EQ(f.len, 8);
  EXPECT_FALSE(f.is_fd());
  ReadingFrame d;
  ASSERT_EQ(decode_reading(f, d), CodecStatus::kOk);
  EXPECT_EQ(d.board, 7);
  EXPECT_EQ(d.counter, 15);
  EXPECT_EQ(d.status, kStatusSpotFault);
  EXPECT_EQ(d.count, 2);
  EXPECT_EQ(d.reading[0].distance, 245);
  EXPECT_TRUE(d.reading[0].has_distance());
  EXPECT_EQ(d.reading[1].spot, 12);
  EXPECT_EQ(d.reading[1].distance, kTooClose);
  EXPECT_FALSE(d.reading[1].has_distance());

  StatusFrame s{3, 4, kStatusSupplyLow, 8, 2, 4870, -5};
  ASSERT_EQ(encode_status(s, f), CodecStatus::kOk);
  EXPECT_EQ(f.id, 0x343u);
  StatusFrame t;
  ASSERT_EQ(decode_status(f, t), CodecStatus::kOk);
  EXPECT_EQ(t.supply_mv, 4870);
  EXPECT_EQ(t.temperature_c, -5);
  EXPECT_EQ(t.spots, 8);
}

TEST(IrBoard, EncoderRefusesOutOfProtocolValues) {
  CanFrame f;
  ReadingFrame r;
  r.reading[0] = {0, 79};  // below the Sharp's 8 cm and not a code
  EXPECT_EQ(encode_reading(r, f), CodecStatus::kOutOfRange);
  r.reading[0] = {0, 801};
  EXPECT_EQ(encode_reading(r, f), CodecStatus::kOutOfRange);
  r.reading[0] = {16, 300};
  EXPECT_EQ(encode_reading(r, f), CodecStatus::kOutOfRange);
  r.reading[0] = {1, 300};
  r.board = 32;
  EXPECT_EQ(encode_reading(r, f), CodecStatus::kOutOfRange);
  r.board = 0;
  r.count = 3;
  EXPECT_EQ(encode_reading(r, f), CodecStatus::kOutOfRange);
}

TEST(IrBoard, DecoderRejectsBadFrames) {
  const CanFrame good = reading_frame(1, 0, 2, 400, 0);
  ReadingFrame d;
  CanFrame bad = good;
  bad.data[4] ^= 0x10;
  EXPECT_EQ(decode_reading(bad, d), CodecStatus::kBadCrc);
  bad = good;
  bad.len = 7;
  EXPECT_EQ(decode_reading(bad, d), CodecStatus::kBadLength);
  bad = good;
  bad.flags = tcss::hal::kFlagFd;
  EXPECT_EQ(decode_reading(bad, d), CodecStatus::kBadLength);
  bad = good;
  bad.id = 0x200;
  EXPECT_EQ(decode_reading(bad, d), CodecStatus::kUnknownId);
  bad = good;
  bad.id = 0x302;  // board 1's frame presented as board 2's: its data ID differs
  EXPECT_EQ(decode_reading(bad, d), CodecStatus::kBadCrc);
}

TEST(IrBoardsRx, CountsBadFramesPerBoardAndKeepsGoodReadings) {
  IrBoardsRx rx(layout());
  rx.start(0);
  EXPECT_TRUE(rx.on_frame(reading_frame(0, 0, 5, 300, 1 * kMs)));
  EXPECT_TRUE(rx.on_frame(reading_frame(1, 0, 7, 500, 2 * kMs)));
  CanFrame crc = reading_frame(0, 1, 5, 310, 3 * kMs);
  crc.data[3] ^= 1;
  rx.on_frame(crc);
  rx.on_frame(reading_frame(0, 3, 5, 320, 4 * kMs));  // counter 1 and 2 missing
  rx.on_frame(reading_frame(0, 3, 5, 320, 5 * kMs));  // duplicate
  rx.on_frame(reading_frame(1, 1, 9, 500, 6 * kMs));  // board 1 has only 8 spots
  rx.on_frame(reading_frame(4, 0, 1, 500, 7 * kMs));  // board 4 is not fitted
  CanFrame other;
  other.id = 0x123;
  other.len = 8;
  EXPECT_FALSE(rx.on_frame(other));
  EXPECT_EQ(rx.counters(0).crc_errors, 1u);
  EXPECT_EQ(rx.counters(0).counter_errors, 2u);
  EXPECT_EQ(rx.counters(0).frames_lost, 2u);  // 1 (the corrupt one) and 2
  EXPECT_EQ(rx.counters(1).unknown_spot, 1u);
  EXPECT_EQ(rx.unknown_board_frames(), 1u);
  ASSERT_EQ(rx.readings(), 3);
  EXPECT_EQ(rx.reading(0).r.distance, 300);
  EXPECT_EQ(rx.reading(1).board, 1);
  EXPECT_EQ(rx.reading(2).r.distance, 320);
  EXPECT_EQ(rx.reading(2).t_rx_ns, 4 * kMs);
  rx.clear_tick();
  EXPECT_EQ(rx.readings(), 0);
}

TEST(IrBoardsRx, ASilentBoardIsStaleWithinThreePeriodsAndLostAfterOneSecond) {
  IrBoardsRx rx(layout());
  rx.start(0);
  std::int64_t t = 0;
  std::uint8_t c0 = 0;
  std::uint8_t c1 = 0;
  // Both boards talk every 40 ms for a second.
  for (; t <= 1000 * kMs; t += 40 * kMs) {
    rx.on_frame(reading_frame(0, c0++ & 15, 1, 600, t));
    rx.on_frame(reading_frame(1, c1++ & 15, 1, 600, t));
    rx.update(t + 4 * kMs);
    ASSERT_EQ(rx.state(0), LinkState::kOperational);
    ASSERT_EQ(rx.state(1), LinkState::kOperational);
  }
  // Board 1 goes silent; board 0 keeps talking. Tick every 4 ms.
  const std::int64_t t_silent = t - 40 * kMs;  // board 1's last frame
  std::int64_t detected = -1;
  for (std::int64_t tick = t; tick < t + 2000 * kMs; tick += 4 * kMs) {
    if ((tick - t) % (40 * kMs) == 0) rx.on_frame(reading_frame(0, c0++ & 15, 1, 600, tick));
    rx.update(tick);
    EXPECT_NE(rx.state(0), LinkState::kStale);
    if (detected < 0 && rx.state(1) == LinkState::kStale) detected = tick;
  }
  ASSERT_GT(detected, 0);
  EXPECT_LE(detected - t_silent, 3 * 40 * kMs + 4 * kMs);  // within 3 periods (+ one tick)
  EXPECT_GT(detected - t_silent, 3 * 40 * kMs - 4 * kMs);
  EXPECT_EQ(rx.state(1), LinkState::kLost);
}

TEST(IrBoardsRx, ABoardNeverHeardFromIsStaleAfterThreePeriods) {
  IrBoardsRx rx(layout());
  rx.start(0);
  rx.update(100 * kMs);
  EXPECT_EQ(rx.state(0), LinkState::kWaitFirstFrame);
  rx.update(124 * kMs);
  EXPECT_EQ(rx.state(0), LinkState::kStale);
  EXPECT_EQ(rx.state(5), LinkState::kWaitFirstFrame);  // not fitted: never stale
}

}  // namespace

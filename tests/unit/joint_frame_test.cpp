// Codecs of the joint-stream frames and the E2E protection: round trips and every malformed
// input (wrong DLC, not FD, unknown ID, bad CRC, counter jump, duplicates, NaN, out of range).
#include "drivers/joint_stream/joint_frame.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>

#include "drivers/axes/axes_link.hpp"
#include "drivers/controller/controller_link.hpp"
#include "drivers/e2e/e2e.hpp"
#include "drivers/joint_stream/joint_stream_rx.hpp"

namespace {

using namespace tcss::drivers;
using tcss::hal::CanFrame;

JointSample sample(std::uint32_t seq, double base) {
  double q[7];
  double qd[7];
  for (int i = 0; i < 7; ++i) {
    q[i] = base + 0.1 * i;
    qd[i] = -0.5 + 0.05 * i;
  }
  JointSample s;
  EXPECT_EQ(make_joint_sample(q, qd, seq, 0, s), CodecStatus::kOk);
  return s;
}

CanFrame frame(std::uint32_t id, std::uint16_t data_id, const JointSample& s) {
  CanFrame f;
  EXPECT_EQ(encode_joint_frame(id, data_id, s, f), CodecStatus::kOk);
  return f;
}

TEST(E2eCrc, KnownCheckValues) {
  const auto* msg = reinterpret_cast<const std::uint8_t*>("123456789");
  EXPECT_EQ(crc16_ccitt(msg, 9), 0x29B1);  // CRC-16/CCITT-FALSE check value
  EXPECT_EQ(static_cast<std::uint8_t>(crc8_j1850_update(msg, 9) ^ 0xFF), 0x4B);  // CRC-8/SAE-J1850
}

// The table-driven CRC (eight bytes per step) against the polynomial division bit by bit, for
// every length up to a CAN FD payload and beyond, from random registers and data.
TEST(E2eCrc, SlicedTablesMatchTheBitwiseDivision) {
  const auto bitwise = [](const std::uint8_t* d, std::size_t n, std::uint16_t crc) {
    for (std::size_t i = 0; i < n; ++i) {
      crc = static_cast<std::uint16_t>(crc ^ (d[i] << 8));
      for (int b = 0; b < 8; ++b) {
        crc = static_cast<std::uint16_t>((crc & 0x8000) ? (crc << 1) ^ 0x1021 : (crc << 1));
      }
    }
    return crc;
  };
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> byte(0, 255);
  std::array<std::uint8_t, 80> data{};
  for (int trial = 0; trial < 20; ++trial) {
    for (auto& b : data)
      b = static_cast<std::uint8_t>(byte(rng));
    const auto start = static_cast<std::uint16_t>(byte(rng) << 8 | byte(rng));
    for (std::size_t n = 0; n <= data.size(); ++n) {
      ASSERT_EQ(crc16_ccitt(data.data(), n, start), bitwise(data.data(), n, start))
          << "length " << n << ", register " << start;
    }
  }
}

TEST(E2eCounter, SequenceJumpsAndDuplicates) {
  E2eCounterCheck c;
  std::uint32_t lost = 0;
  EXPECT_EQ(c.check(10, lost), E2eStatus::kFirst);
  EXPECT_EQ(c.check(11, lost), E2eStatus::kOk);
  EXPECT_EQ(c.check(11, lost), E2eStatus::kRepeated);
  EXPECT_EQ(c.check(14, lost), E2eStatus::kLost);
  EXPECT_EQ(lost, 2u);
  EXPECT_EQ(c.check(255, lost), E2eStatus::kLost);
  EXPECT_EQ(c.check(0, lost), E2eStatus::kOk);  // wraps at 256
  E2eCounterCheck nibble(16);
  EXPECT_EQ(nibble.check(15, lost), E2eStatus::kFirst);
  EXPECT_EQ(nibble.check(0, lost), E2eStatus::kOk);
}

TEST(JointFrame, GivenRandomSamplesWhenEncodedAndDecodedThenIdentical) {
  std::mt19937 rng(1234);
  std::uniform_real_distribution<double> pos(-12.0, 12.0);
  std::uniform_real_distribution<double> vel(-19.0, 19.0);
  for (int n = 0; n < 2000; ++n) {
    double q[7];
    double qd[7];
    for (int i = 0; i < 7; ++i) {
      q[i] = pos(rng);
      qd[i] = vel(rng);
    }
    JointSample s;
    ASSERT_EQ(make_joint_sample(q, qd, rng(), kJointHold, s), CodecStatus::kOk);
    s.counter = static_cast<std::uint8_t>(n);
    const CanFrame f = frame(0x100, 0x1100, s);
    EXPECT_TRUE(f.is_fd());
    EXPECT_EQ(f.len, 64);
    JointSample d;
    ASSERT_EQ(decode_joint_frame(f, 0x1100, d), CodecStatus::kOk);
    EXPECT_EQ(d.seq, s.seq);
    EXPECT_EQ(d.counter, s.counter);
    EXPECT_EQ(d.flags, s.flags);
    EXPECT_EQ(d.q_urad, s.q_urad);
    EXPECT_EQ(d.qdot_urad_s, s.qdot_urad_s);
    for (int i = 0; i < 7; ++i) {
      EXPECT_NEAR(d.q_rad(i), q[i], 0.5e-6);
      EXPECT_NEAR(d.qdot_rad_s(i), qd[i], 0.5e-6);
    }
  }
}

TEST(JointFrame, GivenWrongLengthOrClassicFrameThenBadLength) {
  CanFrame f = frame(0x100, 0x1100, sample(1, 0.2));
  CanFrame shorter = f;
  shorter.len = 48;
  JointSample d;
  EXPECT_EQ(decode_joint_frame(shorter, 0x1100, d), CodecStatus::kBadLength);
  CanFrame classic = f;
  classic.flags = 0;
  classic.len = 8;
  EXPECT_EQ(decode_joint_frame(classic, 0x1100, d), CodecStatus::kBadLength);
  CanFrame not_fd = f;
  not_fd.flags = 0;
  EXPECT_EQ(decode_joint_frame(not_fd, 0x1100, d), CodecStatus::kBadLength);
}

TEST(JointFrame, GivenAnyFlippedBitThenBadCrc) {
  const CanFrame f = frame(0x100, 0x1100, sample(7, -0.3));
  for (int byte = 0; byte < 64; ++byte) {
    for (int bit = 0; bit < 8; ++bit) {
      CanFrame g = f;
      g.data[byte] ^= static_cast<std::uint8_t>(1u << bit);
      JointSample d;
      ASSERT_EQ(decode_joint_frame(g, 0x1100, d), CodecStatus::kBadCrc)
          << "byte " << byte << " bit " << bit;
    }
  }
}

TEST(JointFrame, GivenTheWrongDataIdThenBadCrc) {
  // A frame of another family with a valid CRC of its own is not accepted under this ID.
  const CanFrame f = frame(0x100, 0x1100, sample(7, -0.3));
  JointSample d;
  EXPECT_EQ(decode_joint_frame(f, 0x1101, d), CodecStatus::kBadCrc);
}

TEST(JointFrame, GivenNanInfOrHugeValuesThenEncodeRefuses) {
  double q[7] = {0, 0, 0, 0, 0, 0, 0};
  double qd[7] = {0, 0, 0, 0, 0, 0, 0};
  JointSample s;
  s.seq = 42;
  for (double bad : {std::numeric_limits<double>::quiet_NaN(),
                     std::numeric_limits<double>::infinity(), 13.0, -13.0}) {
    q[3] = bad;
    EXPECT_EQ(make_joint_sample(q, qd, 1, 0, s), CodecStatus::kOutOfRange) << bad;
    EXPECT_EQ(s.seq, 42u);  // untouched on failure
  }
  q[3] = 0;
  qd[6] = 25.0;
  EXPECT_EQ(make_joint_sample(q, qd, 1, 0, s), CodecStatus::kOutOfRange);
  JointSample raw = sample(1, 0.0);
  raw.q_urad[0] = 2'000'000'000;
  CanFrame f;
  EXPECT_EQ(encode_joint_frame(0x100, 0x1100, raw, f), CodecStatus::kOutOfRange);
}

TEST(JointFrame, GivenOutOfRangeValueWithValidCrcThenDecodeRejects) {
  CanFrame f = frame(0x100, 0x1100, sample(3, 0.0));
  const std::int32_t huge = 2'000'000'000;
  std::memcpy(&f.data[8 + 4 * 2], &huge, 4);
  const std::uint16_t crc = e2e_fd_crc(0x1100, f.data.data(), 64);
  f.data[0] = static_cast<std::uint8_t>(crc);
  f.data[1] = static_cast<std::uint8_t>(crc >> 8);
  JointSample d;
  EXPECT_EQ(decode_joint_frame(f, 0x1100, d), CodecStatus::kOutOfRange);
}

TEST(JointFrame, GivenReservedFlagBitsThenRejected) {
  JointSample s = sample(3, 0.0);
  s.flags = 0x80;
  CanFrame f;
  EXPECT_EQ(encode_joint_frame(0x100, 0x1100, s, f), CodecStatus::kReserved);
}

TEST(JointStreamRx, CountsEveryKindOfBadFrameAndKeepsGoodOnes) {
  controller::ControllerLink link;
  auto& rx = link.setpoints();
  JointSample s = sample(0, 0.1);
  std::uint8_t counter = 0;
  auto good = [&](std::uint32_t id, std::uint16_t data_id) {
    s.counter = counter++;
    ++s.seq;
    CanFrame f = frame(id, data_id, s);
    f.t_rx_ns = 1000 * s.seq;
    return f;
  };
  EXPECT_TRUE(link.on_frame(good(controller::kSetpointLeftId, controller::kSetpointLeftDataId)));
  EXPECT_EQ(rx.counters().rx_valid, 1u);
  // Unknown ID: not this link's.
  CanFrame unknown = good(0x555, 0x1100);
  EXPECT_FALSE(link.on_frame(unknown));
  // Bad CRC.
  CanFrame bad = good(controller::kSetpointLeftId, controller::kSetpointLeftDataId);
  bad.data[20] ^= 0x01;
  EXPECT_TRUE(link.on_frame(bad));
  EXPECT_EQ(rx.counters().crc_errors, 1u);
  // Wrong length.
  CanFrame shorter = good(controller::kSetpointLeftId, controller::kSetpointLeftDataId);
  shorter.len = 32;
  link.on_frame(shorter);
  EXPECT_EQ(rx.counters().bad_length, 1u);
  // Counter jump: two counters skipped by the bad frames above, plus one more skipped here.
  ++counter;
  link.on_frame(good(controller::kSetpointLeftId, controller::kSetpointLeftDataId));
  EXPECT_EQ(rx.counters().counter_errors, 1u);
  EXPECT_EQ(rx.counters().frames_lost, 4u);
  EXPECT_EQ(rx.counters().rx_valid, 2u);
  // Duplicate: the same frame again is dropped.
  --counter;
  link.on_frame(good(controller::kSetpointLeftId, controller::kSetpointLeftDataId));
  EXPECT_EQ(rx.counters().duplicates, 1u);
  EXPECT_EQ(rx.counters().rx_valid, 2u);
  EXPECT_EQ(rx.pending(0), 2);
  EXPECT_EQ(rx.pending(1), 0);
  EXPECT_EQ(rx.state(0), LinkState::kOperational);
  EXPECT_EQ(rx.state(1), LinkState::kWaitFirstFrame);
}

// A tick after a stall may take a burst of set points: 256 ms of them are queued in order,
// the rest are counted as queue overflows and the newest still becomes latest().
TEST(JointStreamRx, GivenABurstLongerThanTheQueueThenTheRestIsCountedAndLatestIsTheNewest) {
  controller::ControllerLink link;
  auto& rx = link.setpoints();
  constexpr int kBurst = JointStreamRx::kMaxPerTick + 6;
  static_assert(JointStreamRx::kMaxPerTick * 4 >= 256, "256 ms of 4 ms set points per tick");
  JointSample s = sample(0, 0.1);
  for (int i = 0; i < kBurst; ++i) {
    s.counter = static_cast<std::uint8_t>(i);
    s.seq = static_cast<std::uint32_t>(i);
    CanFrame f = frame(controller::kSetpointLeftId, controller::kSetpointLeftDataId, s);
    f.t_rx_ns = 1000 * (i + 1);
    EXPECT_TRUE(link.on_frame(f));
  }
  EXPECT_EQ(rx.pending(0), JointStreamRx::kMaxPerTick);
  for (int i = 0; i < rx.pending(0); ++i)
    EXPECT_EQ(rx.sample(0, i).seq, static_cast<std::uint32_t>(i));
  EXPECT_EQ(rx.counters().queue_overflows, 6u);
  EXPECT_EQ(rx.counters().rx_valid, static_cast<std::uint64_t>(kBurst));
  EXPECT_EQ(rx.latest(0).seq, static_cast<std::uint32_t>(kBurst - 1));
  rx.clear_tick();
  EXPECT_EQ(rx.pending(0), 0);
}

TEST(AxesLink, SetpointCountersAdvancePerArm) {
  axes::AxesLink link;
  JointSample s = sample(5, 0.0);
  CanFrame a;
  CanFrame b;
  CanFrame c;
  ASSERT_EQ(link.encode_setpoint(0, s, a), CodecStatus::kOk);
  ASSERT_EQ(link.encode_setpoint(0, s, b), CodecStatus::kOk);
  ASSERT_EQ(link.encode_setpoint(1, s, c), CodecStatus::kOk);
  EXPECT_EQ(a.id, axes::kSetpointLeftId);
  EXPECT_EQ(c.id, axes::kSetpointRightId);
  EXPECT_EQ(a.data[2], 0);
  EXPECT_EQ(b.data[2], 1);
  EXPECT_EQ(c.data[2], 0);
  JointSample d;
  EXPECT_EQ(decode_joint_frame(c, axes::kSetpointRightDataId, d), CodecStatus::kOk);
}

}  // namespace

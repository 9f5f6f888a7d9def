#include "drivers/joint_stream/joint_frame.hpp"

#include <cmath>

#include "drivers/e2e/e2e.hpp"

namespace tcss::drivers {
namespace {

constexpr std::uint8_t kKnownFlags =
    kJointHold | kJointModified | kJointPosLimit | kJointVelLimit | kJointAccLimit | kJointFault;
constexpr std::int32_t kPosMaxRaw = static_cast<std::int32_t>(kJointPosMaxAbsRad / kJointPosLsbRad);
constexpr std::int32_t kVelMaxRaw =
    static_cast<std::int32_t>(kJointVelMaxAbsRadS / kJointVelLsbRadS);
static_assert(kPosMaxRaw > 0 && kVelMaxRaw > 0);
static_assert(8 + 4 * kStreamJoints * 2 == kJointFrameLen, "joint frame layout fills 64 bytes");

void put_u32(std::uint8_t* p, std::uint32_t v) noexcept {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
  p[2] = static_cast<std::uint8_t>(v >> 16);
  p[3] = static_cast<std::uint8_t>(v >> 24);
}

std::uint32_t get_u32(const std::uint8_t* p) noexcept {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}

bool quantise(double v, double lsb, std::int32_t max_raw, std::int32_t& out) noexcept {
  if (!std::isfinite(v)) return false;
  const double r = std::nearbyint(v / lsb);
  if (std::fabs(r) > max_raw) return false;
  out = static_cast<std::int32_t>(r);
  return true;
}

bool raw_in_range(std::int32_t v, std::int32_t max_raw) noexcept {
  return v >= -max_raw && v <= max_raw;
}

}  // namespace

CodecStatus make_joint_sample(const double* q_rad, const double* qdot_rad_s, std::uint32_t seq,
                              std::uint8_t flags, JointSample& out) noexcept {
  JointSample s;
  s.seq = seq;
  s.flags = flags;
  for (int i = 0; i < kStreamJoints; ++i) {
    if (!quantise(q_rad[i], kJointPosLsbRad, kPosMaxRaw, s.q_urad[i]) ||
        !quantise(qdot_rad_s[i], kJointVelLsbRadS, kVelMaxRaw, s.qdot_urad_s[i])) {
      return CodecStatus::kOutOfRange;
    }
  }
  s.counter = out.counter;
  out = s;
  return CodecStatus::kOk;
}

CodecStatus encode_joint_frame(std::uint32_t can_id, std::uint16_t data_id, const JointSample& s,
                               hal::CanFrame& out) noexcept {
  if ((s.flags & ~kKnownFlags) != 0) return CodecStatus::kReserved;
  for (int i = 0; i < kStreamJoints; ++i) {
    if (!raw_in_range(s.q_urad[i], kPosMaxRaw) || !raw_in_range(s.qdot_urad_s[i], kVelMaxRaw)) {
      return CodecStatus::kOutOfRange;
    }
  }
  hal::CanFrame f;
  f.id = can_id;
  f.len = kJointFrameLen;
  f.flags = hal::kFlagFd | hal::kFlagBrs;
  std::uint8_t* d = f.data.data();
  d[2] = s.counter;
  d[3] = s.flags;
  put_u32(d + 4, s.seq);
  for (int i = 0; i < kStreamJoints; ++i) {
    put_u32(d + 8 + 4 * i, static_cast<std::uint32_t>(s.q_urad[i]));
    put_u32(d + 36 + 4 * i, static_cast<std::uint32_t>(s.qdot_urad_s[i]));
  }
  const std::uint16_t crc = e2e_fd_crc(data_id, d, kJointFrameLen);
  d[0] = static_cast<std::uint8_t>(crc & 0xFF);
  d[1] = static_cast<std::uint8_t>(crc >> 8);
  out = f;
  return CodecStatus::kOk;
}

CodecStatus decode_joint_frame(const hal::CanFrame& f, std::uint16_t data_id,
                               JointSample& s) noexcept {
  if (!f.is_fd() || f.len != kJointFrameLen) return CodecStatus::kBadLength;
  const std::uint8_t* d = f.data.data();
  const std::uint16_t crc = static_cast<std::uint16_t>(d[0] | (d[1] << 8));
  if (crc != e2e_fd_crc(data_id, d, kJointFrameLen)) return CodecStatus::kBadCrc;
  if ((d[3] & ~kKnownFlags) != 0) return CodecStatus::kReserved;
  JointSample r;
  r.counter = d[2];
  r.flags = d[3];
  r.seq = get_u32(d + 4);
  for (int i = 0; i < kStreamJoints; ++i) {
    r.q_urad[i] = static_cast<std::int32_t>(get_u32(d + 8 + 4 * i));
    r.qdot_urad_s[i] = static_cast<std::int32_t>(get_u32(d + 36 + 4 * i));
    if (!raw_in_range(r.q_urad[i], kPosMaxRaw) || !raw_in_range(r.qdot_urad_s[i], kVelMaxRaw)) {
      return CodecStatus::kOutOfRange;
    }
  }
  s = r;
  return CodecStatus::kOk;
}

}  // namespace tcss::drivers

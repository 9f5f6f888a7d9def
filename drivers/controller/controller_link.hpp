// The controller (main computer) link on the controller bus (CAN FD, default vcan1).
//
// Wire (docs/can-frames.md, docs/tcss.dbc):
//   0x100 CtrlSetpointL  main computer → tcss, every 4 ms: left arm  q_ref_ic, qdot_ref_ic
//   0x101 CtrlSetpointR  main computer → tcss, every 4 ms: right arm q_ref_ic, qdot_ref_ic
//   0x110..0x11F the Instruction / value / string channels (section 4.2.1): requests
//                0x110 (left) / 0x111 (right) in, answers 0x118 / 0x119 out
//                (drivers/controller/protocol_frames.hpp, docs/protocol.md).
// Layout of the set points: the joint-stream frame (drivers/joint_stream/joint_frame.hpp).
#pragma once

#include <array>
#include <cstdint>

#include "drivers/controller/protocol_frames.hpp"
#include "drivers/e2e/e2e.hpp"
#include "drivers/e2e/frame_spec.hpp"
#include "drivers/joint_stream/joint_stream_rx.hpp"

namespace tcss::drivers::controller {

inline constexpr std::uint32_t kSetpointLeftId = 0x100;
inline constexpr std::uint32_t kSetpointRightId = 0x101;
inline constexpr std::uint16_t kSetpointLeftDataId = 0x1100;
inline constexpr std::uint16_t kSetpointRightDataId = 0x1101;
/// Receive filter for the controller bus: 0x100..0x11F.
inline constexpr std::uint32_t kFilterId = 0x100;
inline constexpr std::uint32_t kFilterMask = 0x7E0;

inline constexpr FrameSpec kFrames[] = {
    {"CtrlSetpointL", kSetpointLeftId, 64, true, BusId::kController, "MainComputer",
     kSetpointLeftDataId, 4000},
    {"CtrlSetpointR", kSetpointRightId, 64, true, BusId::kController, "MainComputer",
     kSetpointRightDataId, 4000},
};

/// Error counters of the protocol requests, published in telemetry.
struct ProtocolRxCounters {
  std::uint64_t rx_valid = 0;
  std::uint64_t crc_errors = 0;
  std::uint64_t bad_length = 0;
  std::uint64_t arm_mismatch = 0;
  std::uint64_t unknown_instruction = 0;
  std::uint64_t unterminated_string = 0;
  std::uint64_t reserved = 0;
  std::uint64_t unknown_id = 0;  ///< 0x112..0x11F (answers included: tcss only sends those)
  std::uint64_t duplicates = 0;
  std::uint64_t counter_errors = 0;  ///< counter jumps and duplicates
  std::uint64_t frames_lost = 0;     ///< requests missing according to the counter
  std::uint64_t queue_overflows = 0;
};

/// Receiver of the protocol requests of both arms: validates, checks counters and queues the
/// requests that arrived for the current tick. Control task only; fixed capacity.
class ProtocolRx {
 public:
  /// Requests kept between two clear_tick() calls (both arms). The main computer sends one per
  /// arm per 100 ms, so more than a few in one tick means a misbehaving client.
  static constexpr int kMaxPerTick = 8;

  /// True for the whole protocol range 0x110..0x11F.
  [[nodiscard]] static constexpr bool owns(std::uint32_t id) noexcept {
    return (id & 0x7F0U) == 0x110U;
  }

  /// @rt_safe Handles one frame of the range; invalid frames are counted and dropped.
  ProtocolCodecStatus on_frame(const hal::CanFrame& f) noexcept {
    if (!is_request_id(f.id)) {
      ++counters_.unknown_id;
      return ProtocolCodecStatus::kUnknownId;
    }
    ProtocolMessage m;
    const ProtocolCodecStatus st = decode_request(f, m);
    switch (st) {
      case ProtocolCodecStatus::kOk:
        break;
      case ProtocolCodecStatus::kBadLength:
        ++counters_.bad_length;
        return st;
      case ProtocolCodecStatus::kBadCrc:
        ++counters_.crc_errors;
        return st;
      case ProtocolCodecStatus::kArmMismatch:
        ++counters_.arm_mismatch;
        return st;
      case ProtocolCodecStatus::kUnknownInstruction:
        ++counters_.unknown_instruction;
        return st;
      case ProtocolCodecStatus::kUnterminatedString:
        ++counters_.unterminated_string;
        return st;
      case ProtocolCodecStatus::kReserved:
        ++counters_.reserved;
        return st;
      case ProtocolCodecStatus::kUnknownId:
        ++counters_.unknown_id;
        return st;
    }
    std::uint32_t lost = 0;
    const E2eStatus e = counter_checks_[m.arm].check(m.counter, lost);
    if (e == E2eStatus::kRepeated) {
      ++counters_.duplicates;
      ++counters_.counter_errors;
      return ProtocolCodecStatus::kOk;
    }
    if (e == E2eStatus::kLost) {
      ++counters_.counter_errors;
      counters_.frames_lost += lost;
    }
    ++counters_.rx_valid;
    if (count_ == kMaxPerTick) {
      ++counters_.queue_overflows;
      return ProtocolCodecStatus::kOk;
    }
    queue_[static_cast<std::size_t>(count_++)] = m;
    return ProtocolCodecStatus::kOk;
  }

  /// Requests queued since the last clear_tick(), oldest first, both arms.
  [[nodiscard]] int pending() const noexcept { return count_; }
  [[nodiscard]] const ProtocolMessage* requests() const noexcept { return queue_.data(); }
  /// @rt_safe Empties the per-tick queue (call at the end of each tick).
  void clear_tick() noexcept { count_ = 0; }

  /// @rt_safe Packs an answer with this link's next counter for m.arm. False (nothing
  /// consumed) if the message does not encode.
  [[nodiscard]] bool make_answer(const ProtocolMessage& m, hal::CanFrame& out) noexcept {
    if (m.arm >= kProtocolArms) return false;
    ProtocolMessage a = m;
    a.counter = tx_counter_[m.arm];
    if (encode_answer(a, out) != ProtocolCodecStatus::kOk) return false;
    ++tx_counter_[m.arm];
    return true;
  }

  [[nodiscard]] const ProtocolRxCounters& counters() const noexcept { return counters_; }

 private:
  std::array<E2eCounterCheck, kProtocolArms> counter_checks_{};
  std::array<ProtocolMessage, kMaxPerTick> queue_{};
  int count_ = 0;
  std::array<std::uint8_t, kProtocolArms> tx_counter_{0, 0};
  ProtocolRxCounters counters_{};
};

/// The main computer's frames: the set-point stream (both arms) and the protocol requests.
class ControllerLink {
 public:
  explicit ControllerLink(StreamTimeouts timeouts = {}) noexcept
      : setpoints_(kSetpointLeftId, kSetpointRightId, kSetpointLeftDataId, kSetpointRightDataId,
                   timeouts) {}

  /// @rt_safe True if the frame was this link's (valid or not); false for an unknown ID.
  bool on_frame(const hal::CanFrame& f) noexcept {
    if (ProtocolRx::owns(f.id)) {
      (void)protocol_.on_frame(f);
      return true;
    }
    if (!setpoints_.owns(f.id)) return false;
    (void)setpoints_.on_frame(f);
    return true;
  }
  /// @rt_safe
  void update(std::int64_t t_ns) noexcept { setpoints_.update(t_ns); }

  [[nodiscard]] JointStreamRx& setpoints() noexcept { return setpoints_; }
  [[nodiscard]] const JointStreamRx& setpoints() const noexcept { return setpoints_; }
  [[nodiscard]] ProtocolRx& protocol() noexcept { return protocol_; }
  [[nodiscard]] const ProtocolRx& protocol() const noexcept { return protocol_; }

 private:
  JointStreamRx setpoints_;
  ProtocolRx protocol_;
};

}  // namespace tcss::drivers::controller

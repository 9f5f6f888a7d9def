// Sending one joint-stream frame from an emulated peer: stamp the stream's counter, encode,
// send with one retry on a full queue, and advance the counter only when the frame went out.
#pragma once

#include <cstdint>

#include "drivers/joint_stream/joint_frame.hpp"
#include "hal/can_bus.hpp"

namespace tcss::sim {

/// @rt_safe True when the frame was sent; `s.counter` is set to `counter` either way.
[[nodiscard]] inline bool send_joint_frame(hal::CanBus& bus, std::uint32_t can_id,
                                           std::uint16_t data_id, drivers::JointSample& s,
                                           std::uint8_t& counter) noexcept {
  s.counter = counter;
  hal::CanFrame f;
  if (drivers::encode_joint_frame(can_id, data_id, s, f) != drivers::CodecStatus::kOk) {
    return false;
  }
  hal::IoResult r = bus.try_send(f);
  if (r == hal::IoResult::kEmpty) r = bus.try_send(f);
  if (r != hal::IoResult::kOk) return false;
  ++counter;
  return true;
}

}  // namespace tcss::sim

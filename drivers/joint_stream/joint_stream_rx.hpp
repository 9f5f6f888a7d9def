// JointStreamRx: receiver of one two-arm joint stream (left and right CAN IDs): validates and
// decodes frames, checks E2E counters, runs one StreamMonitor per arm, and queues the samples
// that arrived for the current tick. Used by the controller link (set points) and the axes
// link (feedback). Called only by the control task. Fixed capacity, no allocation.
#pragma once

#include <array>
#include <cstdint>

#include "drivers/e2e/e2e.hpp"
#include "drivers/joint_stream/joint_frame.hpp"
#include "drivers/joint_stream/stream_monitor.hpp"
#include "hal/can_frame.hpp"

namespace tcss::drivers {

inline constexpr int kStreamArms = 2;

/// Per-stream error counters, published in telemetry.
struct StreamCounters {
  std::uint64_t rx_valid = 0;
  std::uint64_t crc_errors = 0;
  std::uint64_t counter_errors = 0;  ///< counter jumps (frames lost upstream) and duplicates
  std::uint64_t frames_lost = 0;     ///< frames missing according to the counter
  std::uint64_t duplicates = 0;
  std::uint64_t bad_length = 0;
  std::uint64_t out_of_range = 0;
  std::uint64_t reserved_bits = 0;
  std::uint64_t queue_overflows = 0;  ///< samples beyond kMaxPerTick in one tick (oldest kept)
};

class JointStreamRx {
 public:
  /// Samples kept per arm between two clear_tick() calls: a tick after a long stall (the timer
  /// skips ahead after 3 catch-up ticks) may take this many set points at once (256 ms; a
  /// stall of a few tens of ms is common on a shared machine, see docs/timing.md).
  static constexpr int kMaxPerTick = 64;

  JointStreamRx(std::uint32_t id_left, std::uint32_t id_right, std::uint16_t data_id_left,
                std::uint16_t data_id_right, StreamTimeouts timeouts = {}) noexcept;

  /// True when the frame's ID belongs to this stream.
  [[nodiscard]] bool owns(std::uint32_t can_id) const noexcept {
    return can_id == ids_[0] || can_id == ids_[1];
  }

  /// @rt_safe Handles one frame of this stream (owns(f.id) must hold). Returns the codec
  /// status; invalid frames are counted and dropped.
  CodecStatus on_frame(const hal::CanFrame& f) noexcept;

  /// @rt_safe Runs both monitors to tick time t_ns.
  void update(std::int64_t t_ns) noexcept {
    for (auto& m : monitors_)
      m.update(t_ns);
  }

  /// Samples queued for `arm` since the last clear_tick(), oldest first.
  [[nodiscard]] int pending(int arm) const noexcept { return count_[arm]; }
  [[nodiscard]] const JointSample& sample(int arm, int i) const noexcept { return queue_[arm][i]; }
  /// @rt_safe The receive time of sample(arm, i).
  [[nodiscard]] std::int64_t sample_t_rx_ns(int arm, int i) const noexcept {
    return queue_t_rx_[arm][i];
  }
  /// The newest valid sample of `arm` ever received (valid once has_latest(arm)).
  [[nodiscard]] const JointSample& latest(int arm) const noexcept { return latest_[arm]; }
  [[nodiscard]] bool has_latest(int arm) const noexcept { return has_latest_[arm]; }
  /// @rt_safe The receive time of latest(arm).
  [[nodiscard]] std::int64_t latest_t_rx_ns(int arm) const noexcept { return latest_t_rx_[arm]; }
  /// @rt_safe Whether samples of `arm` went beyond the queue since the last clear_tick() (then
  /// latest(arm) is newer than the last queued sample).
  [[nodiscard]] bool overflowed(int arm) const noexcept { return overflowed_[arm]; }
  /// @rt_safe Empties the per-tick queues (call at the end of each tick).
  void clear_tick() noexcept {
    count_ = {0, 0};
    overflowed_ = {false, false};
  }

  [[nodiscard]] LinkState state(int arm) const noexcept { return monitors_[arm].state(); }
  [[nodiscard]] const StreamMonitor& monitor(int arm) const noexcept { return monitors_[arm]; }
  [[nodiscard]] const StreamCounters& counters() const noexcept { return counters_; }
  void reset() noexcept;

 private:
  std::array<std::uint32_t, kStreamArms> ids_;
  std::array<std::uint16_t, kStreamArms> data_ids_;
  std::array<StreamMonitor, kStreamArms> monitors_;
  std::array<E2eCounterCheck, kStreamArms> counter_checks_{};
  std::array<std::array<JointSample, kMaxPerTick>, kStreamArms> queue_{};
  std::array<std::array<std::int64_t, kMaxPerTick>, kStreamArms> queue_t_rx_{};
  std::array<int, kStreamArms> count_{0, 0};
  std::array<bool, kStreamArms> overflowed_{false, false};
  std::array<JointSample, kStreamArms> latest_{};
  std::array<std::int64_t, kStreamArms> latest_t_rx_{};
  std::array<bool, kStreamArms> has_latest_{false, false};
  StreamCounters counters_{};
};

}  // namespace tcss::drivers

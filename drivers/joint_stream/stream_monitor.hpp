// StreamMonitor: the link state machine of one periodic frame stream (one CAN ID), driven by
// the control task with receive timestamps and logical tick times; pure, no clock of its own.
//
//   kWaitFirstFrame --frame--> kOperational --age > stale_after--> kStale
//   kStale --frame--> kOperational          kStale --age > lost_after--> kLost
//   kLost: latched until reset(); frames are still counted but the stream stays lost.
//
// `age` is the tick time minus the receive time of the newest valid frame. With the 4 ms
// stream and the defaults below, kStale means one cycle missing (age over 1.5 periods) and
// kLost three cycles missing (age over 3.5 periods); see docs/safety.md.
#pragma once

#include <cstdint>

namespace tcss::drivers {

enum class LinkState : std::uint8_t { kWaitFirstFrame, kOperational, kStale, kLost };

[[nodiscard]] constexpr const char* to_string(LinkState s) noexcept {
  switch (s) {
    case LinkState::kWaitFirstFrame:
      return "wait_first_frame";
    case LinkState::kOperational:
      return "operational";
    case LinkState::kStale:
      return "stale";
    case LinkState::kLost:
      return "lost";
  }
  return "?";
}

struct StreamTimeouts {
  std::int64_t stale_after_ns = 6'000'000;  ///< 1 missing 4 ms cycle, 2 ms jitter allowance
  std::int64_t lost_after_ns = 14'000'000;  ///< 3 missing cycles, 2 ms jitter allowance
};

class StreamMonitor {
 public:
  explicit StreamMonitor(StreamTimeouts t = {}) noexcept : t_(t) {}

  /// @rt_safe A valid frame received at t_rx_ns.
  void on_frame(std::int64_t t_rx_ns) noexcept {
    if (t_rx_ns > t_last_ns_ || !have_frame_) t_last_ns_ = t_rx_ns;
    have_frame_ = true;
    if (state_ != LinkState::kLost) state_ = LinkState::kOperational;
  }

  /// @rt_safe Advances the state machine to tick time t_ns; returns the new state.
  LinkState update(std::int64_t t_ns) noexcept {
    if (!have_frame_ || state_ == LinkState::kLost) return state_;
    const std::int64_t age = t_ns - t_last_ns_;
    if (age > t_.lost_after_ns) {
      state_ = LinkState::kLost;
    } else if (age > t_.stale_after_ns) {
      state_ = LinkState::kStale;
    }
    return state_;
  }

  void reset() noexcept {
    state_ = LinkState::kWaitFirstFrame;
    have_frame_ = false;
  }

  [[nodiscard]] LinkState state() const noexcept { return state_; }
  [[nodiscard]] std::int64_t t_last_frame_ns() const noexcept { return t_last_ns_; }
  [[nodiscard]] const StreamTimeouts& timeouts() const noexcept { return t_; }

 private:
  StreamTimeouts t_;
  LinkState state_ = LinkState::kWaitFirstFrame;
  std::int64_t t_last_ns_ = 0;
  bool have_frame_ = false;
};

}  // namespace tcss::drivers

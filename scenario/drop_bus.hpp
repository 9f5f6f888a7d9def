// DroppingBus: a scenario's flaky bus (docs/scenarios.md, [[fault]] kind = "drop"). It wraps
// the world's own endpoint of a bus and loses, within each window of time, every n-th frame
// the world sends (optionally only one CAN ID): the firmware never sees them. Receiving passes
// through. Fixed capacity; no allocation; the sender is told the frame went out, as on a wire
// that loses it.
#pragma once

#include <array>
#include <cstdint>

#include "hal/can_bus.hpp"

namespace tcss::scenario {

class DroppingBus final : public hal::CanBus {
 public:
  static constexpr int kMaxWindows = 16;
  struct Window {
    std::int64_t from_ns = 0;
    std::int64_t to_ns = 0;
    int every = 1;              ///< lose frame n·every of the window (1: all)
    std::int64_t id = -1;       ///< only this CAN ID; -1: any
    std::uint64_t seen = 0;     ///< frames that matched the window
    std::uint64_t dropped = 0;  ///< frames lost in it
  };

  /// `now_ns` is read at every send: the owner keeps it at the current time.
  DroppingBus(hal::CanBus& inner, const std::int64_t* now_ns) noexcept
      : inner_(inner), now_ns_(now_ns) {}

  /// Init time. False when full.
  bool add_window(const Window& w) noexcept {
    if (count_ == kMaxWindows) return false;
    windows_[static_cast<std::size_t>(count_++)] = w;
    return true;
  }
  [[nodiscard]] int window_count() const noexcept { return count_; }
  [[nodiscard]] const Window& window(int i) const noexcept {
    return windows_[static_cast<std::size_t>(i)];
  }
  /// Init time: the window to place (its times, once the start time is known).
  [[nodiscard]] Window& window_mut(int i) noexcept { return windows_[static_cast<std::size_t>(i)]; }
  [[nodiscard]] std::uint64_t dropped() const noexcept { return dropped_; }

  /// @rt_safe
  [[nodiscard]] hal::IoResult try_send(const hal::CanFrame& frame) noexcept override {
    const std::int64_t now = *now_ns_;
    bool lose = false;
    for (int i = 0; i < count_; ++i) {
      Window& w = windows_[static_cast<std::size_t>(i)];
      if (now < w.from_ns || now >= w.to_ns) continue;
      if (w.id >= 0 && static_cast<std::int64_t>(frame.id) != w.id) continue;
      ++w.seen;
      if (w.seen % static_cast<std::uint64_t>(w.every) == 0) {
        ++w.dropped;
        lose = true;
      }
    }
    if (lose) {
      ++dropped_;
      return hal::IoResult::kOk;
    }
    return inner_.try_send(frame);
  }
  /// @rt_safe
  [[nodiscard]] hal::IoResult try_receive(hal::CanFrame& frame) noexcept override {
    return inner_.try_receive(frame);
  }
  [[nodiscard]] int poll_fd() const noexcept override { return inner_.poll_fd(); }
  [[nodiscard]] bool wait_for_frame(std::int64_t timeout_ns) noexcept override {
    return inner_.wait_for_frame(timeout_ns);
  }
  [[nodiscard]] const hal::CanBusStats& stats() const noexcept override { return inner_.stats(); }
  [[nodiscard]] const char* name() const noexcept override { return inner_.name(); }
  [[nodiscard]] int last_errno() const noexcept override { return inner_.last_errno(); }

 private:
  hal::CanBus& inner_;
  const std::int64_t* now_ns_;
  std::array<Window, kMaxWindows> windows_{};
  int count_ = 0;
  std::uint64_t dropped_ = 0;
};

}  // namespace tcss::scenario

// MemoryCanHub / MemoryCanBus: an in-memory CAN bus for one process (tests and lockstep
// runs). Same semantics as the other transports: every other endpoint on the hub receives each
// frame, no echo unless receive_own, filters, FD frames, a receive timestamp from the hub's
// clock. Fixed capacities; no allocation after construction; single-threaded use only.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "hal/can_bus.hpp"
#include "hal/clock.hpp"

namespace tcss::hal {

class MemoryCanHub;

class MemoryCanBus final : public CanBus {
 public:
  static constexpr std::size_t kInbox = 1024;  ///< frames an endpoint holds before overflowing

  [[nodiscard]] IoResult try_send(const CanFrame& frame) noexcept override;
  [[nodiscard]] IoResult try_receive(CanFrame& frame) noexcept override {
    if (count_ == 0) return IoResult::kEmpty;
    frame = inbox_[head_];
    head_ = (head_ + 1) % kInbox;
    --count_;
    ++stats_.rx_frames;
    return IoResult::kOk;
  }
  [[nodiscard]] bool wait_for_frame(std::int64_t) noexcept override { return count_ != 0; }
  [[nodiscard]] const CanBusStats& stats() const noexcept override { return stats_; }
  [[nodiscard]] const char* name() const noexcept override { return name_; }
  [[nodiscard]] std::size_t pending() const noexcept { return count_; }

  /// Test hook: the next n try_send() calls report a full queue (kEmpty) and send nothing.
  void inject_tx_full(std::uint32_t n) noexcept { tx_full_injections_ = n; }

 private:
  friend class MemoryCanHub;
  void deliver(const CanFrame& f) noexcept {
    if (count_ == kInbox) {
      ++stats_.rx_overflows;
      return;
    }
    inbox_[(head_ + count_) % kInbox] = f;
    ++count_;
  }

  MemoryCanHub* hub_ = nullptr;
  std::uint32_t index_ = 0;
  CanBusOptions opt_{};
  CanBusStats stats_{};
  const char* name_ = "mem";
  std::array<CanFrame, kInbox> inbox_{};
  std::size_t head_ = 0;
  std::size_t count_ = 0;
  std::uint32_t tx_full_injections_ = 0;
};

/// A bus with up to kMaxEndpoints nodes. Endpoints live inside the hub.
class MemoryCanHub {
 public:
  static constexpr std::size_t kMaxEndpoints = 8;

  MemoryCanHub(const char* name, const Clock& clock) noexcept : name_(name), clock_(clock) {}
  MemoryCanHub(const MemoryCanHub&) = delete;
  MemoryCanHub& operator=(const MemoryCanHub&) = delete;

  /// A new node on this bus, or nullptr when all kMaxEndpoints are taken. Init-time.
  MemoryCanBus* attach(const CanBusOptions& opt = {}) noexcept {
    if (used_ == kMaxEndpoints) return nullptr;
    MemoryCanBus& ep = endpoints_[used_];
    ep.hub_ = this;
    ep.index_ = static_cast<std::uint32_t>(used_);
    ep.opt_ = opt;
    ep.name_ = name_;
    ++used_;
    return &ep;
  }

  [[nodiscard]] const char* name() const noexcept { return name_; }
  [[nodiscard]] std::uint64_t frames() const noexcept { return frames_; }

 private:
  friend class MemoryCanBus;
  void broadcast(std::uint32_t from, CanFrame f) noexcept {
    f.t_rx_ns = clock_.now_ns();
    ++frames_;
    for (std::size_t i = 0; i < used_; ++i) {
      MemoryCanBus& ep = endpoints_[i];
      CanFrame g = f;
      if (i == from) {
        if (!ep.opt_.receive_own) continue;
        g.flags = static_cast<std::uint8_t>(g.flags | kFlagEcho);
      }
      if (!ep.opt_.rx_enabled) continue;
      if ((g.is_fd() && !ep.opt_.fd) || !passes_filters(ep.opt_, g)) {
        ++ep.stats_.filtered_out;
        continue;
      }
      ep.deliver(g);
    }
  }

  const char* name_;
  const Clock& clock_;
  std::array<MemoryCanBus, kMaxEndpoints> endpoints_{};
  std::size_t used_ = 0;
  std::uint64_t frames_ = 0;
};

inline IoResult MemoryCanBus::try_send(const CanFrame& frame) noexcept {
  if (hub_ == nullptr) {
    ++stats_.tx_errors;
    return IoResult::kError;
  }
  if (tx_full_injections_ > 0) {
    --tx_full_injections_;
    ++stats_.tx_full;
    return IoResult::kEmpty;
  }
  const bool bad_len =
      frame.is_fd() ? (!valid_fd_len(frame.len) || !opt_.fd) : frame.len > kCanMaxDlen;
  if (bad_len) {
    ++stats_.tx_errors;
    return IoResult::kError;
  }
  CanFrame f = frame;
  f.flags = static_cast<std::uint8_t>(f.flags & ~kFlagEcho);
  hub_->broadcast(index_, f);
  ++stats_.tx_frames;
  return IoResult::kOk;
}

}  // namespace tcss::hal

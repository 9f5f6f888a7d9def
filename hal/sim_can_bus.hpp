// SimCanBus: the userspace CAN transport for kernels without CAN (docs/sim-transport.md).
//
// A named bus is one POSIX shared-memory segment, /dev/shm/tcss-bus-<name>, holding a
// broadcast ring of kSlots frame slots. Every process that opens the same name is a node on
// the same bus. Sending claims the next slot with one atomic fetch_add and publishes it with
// a per-slot sequence number (seqlock); each node reads with its own cursor, so every other
// node sees every frame, in one global order, exactly as on a CAN bus. Semantics follow
// CAN_RAW: no echo of a node's own frames unless receive_own is set (then marked kFlagEcho),
// ID/mask filters, classical and FD frames, and a receive timestamp — the CLOCK_MONOTONIC time
// at which the sender put the frame on the bus (all processes of one machine share that clock).
// A reader that falls more than kSlots frames behind loses the oldest frames; it counts them
// in rx_overflows (like SO_RXQ_OVFL) and resynchronises. Nothing ever blocks except
// wait_for_frame(), which sleeps on a futex in the segment that senders wake.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "hal/can_bus.hpp"

namespace tcss::hal {

namespace sim_detail {
struct Segment;
}

class SimCanBus final : public CanBus {
 public:
  static constexpr std::size_t kSlots = 4096;  ///< frames the ring holds (power of two)

  SimCanBus() = default;
  ~SimCanBus() override;
  SimCanBus(const SimCanBus&) = delete;
  SimCanBus& operator=(const SimCanBus&) = delete;

  /// Joins (creating if needed) the bus `name` ([A-Za-z0-9_.-], ≤ 32 chars). Init-time.
  /// Returns false and sets error() to a sentence on failure.
  [[nodiscard]] bool open(const std::string& name, const CanBusOptions& opt);
  void close() noexcept;

  /// Removes the shared-memory segment of `name` (nodes that have it open keep working).
  static bool unlink(const std::string& name);

  [[nodiscard]] IoResult try_send(const CanFrame& frame) noexcept override;
  [[nodiscard]] IoResult try_receive(CanFrame& frame) noexcept override;
  [[nodiscard]] bool wait_for_frame(std::int64_t timeout_ns) noexcept override;
  [[nodiscard]] const CanBusStats& stats() const noexcept override { return stats_; }
  [[nodiscard]] const char* name() const noexcept override { return name_.c_str(); }
  [[nodiscard]] int last_errno() const noexcept override { return last_errno_; }
  [[nodiscard]] const std::string& error() const noexcept { return error_; }
  [[nodiscard]] std::uint32_t node_id() const noexcept { return node_id_; }

 private:
  sim_detail::Segment* seg_ = nullptr;
  std::uint64_t cursor_ = 0;
  std::uint32_t node_id_ = 0;
  CanBusOptions opt_{};
  CanBusStats stats_{};
  std::string name_;
  std::string error_;
  int last_errno_ = 0;
};

}  // namespace tcss::hal

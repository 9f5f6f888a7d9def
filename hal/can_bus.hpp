// The CAN bus interface every transport implements: SocketCAN (SocketCanBus), the userspace
// sim transport (SimCanBus), the in-memory fake for tests (FakeCanBus) and the log player.
// All calls are non-blocking and real-time safe after open().
#pragma once

#include <cstddef>
#include <cstdint>

#include "hal/can_frame.hpp"

namespace tcss::hal {

/// Three-way result of a non-blocking bus call (STYLE.md 3).
enum class IoResult : std::uint8_t {
  kOk,     ///< one frame moved
  kEmpty,  ///< try_receive: nothing pending; try_send: queue full (ENOBUFS/EAGAIN), try later
  kError,  ///< the bus failed; see the statistics and last_errno()
};

/// One receive filter, CAN_RAW semantics: a frame passes when (frame.id & mask) == (id & mask)
/// and, when match_extended is set, its extended flag equals `extended`.
struct CanFilter {
  std::uint32_t id = 0;
  std::uint32_t mask = 0;  ///< 0 passes everything
  bool extended = false;
  bool match_extended = false;
};

inline constexpr std::size_t kMaxFilters = 16;

/// Counters of one bus endpoint; monotonically increasing, read by telemetry.
struct CanBusStats {
  std::uint64_t rx_frames = 0;
  std::uint64_t tx_frames = 0;
  std::uint64_t tx_full = 0;  ///< try_send returned kEmpty (queue full)
  std::uint64_t tx_errors = 0;
  std::uint64_t rx_errors = 0;
  std::uint64_t rx_overflows = 0;      ///< frames the transport lost before we read them
  std::uint64_t error_frames = 0;      ///< CAN error frames received (CAN_RAW_ERR_FILTER)
  std::uint32_t last_error_class = 0;  ///< CAN_ERR_* class bits of the last error frame
  std::uint64_t filtered_out = 0;      ///< frames a software filter rejected (sim transport)
};

/// Options for opening a bus.
struct CanBusOptions {
  bool fd = true;                ///< accept and send CAN FD frames
  bool receive_own = false;      ///< deliver own sent frames back (CAN_RAW_RECV_OWN_MSGS)
  bool error_frames = true;      ///< subscribe to error frames (CAN_RAW_ERR_FILTER)
  bool rx_enabled = true;        ///< false: a send-only handle that receives nothing
  std::size_t filter_count = 0;  ///< 0: receive everything
  CanFilter filters[kMaxFilters]{};
};

class CanBus {
 public:
  virtual ~CanBus() = default;

  /// @rt_safe Sends one frame without blocking.
  [[nodiscard]] virtual IoResult try_send(const CanFrame& frame) noexcept = 0;
  /// @rt_safe Takes one pending frame without blocking; sets frame.t_rx_ns.
  [[nodiscard]] virtual IoResult try_receive(CanFrame& frame) noexcept = 0;
  /// A file descriptor that becomes readable when a frame is pending, or -1 (poll()-able).
  [[nodiscard]] virtual int poll_fd() const noexcept { return -1; }
  /// Waits up to timeout_ns until a frame may be pending (true) or the time ran out (false).
  /// The rx task's one blocking call; never called by the control task. The default polls
  /// poll_fd(), or sleeps for the timeout when there is none.
  [[nodiscard]] virtual bool wait_for_frame(std::int64_t timeout_ns) noexcept;
  [[nodiscard]] virtual const CanBusStats& stats() const noexcept = 0;
  [[nodiscard]] virtual const char* name() const noexcept = 0;
  /// errno of the last kError, 0 if none.
  [[nodiscard]] virtual int last_errno() const noexcept { return 0; }
};

/// @rt_safe Software filter test with CAN_RAW semantics (used by transports without kernel
/// filters). An empty filter list passes every frame.
[[nodiscard]] inline bool passes_filters(const CanBusOptions& opt, const CanFrame& f) noexcept {
  if (f.is_error()) return opt.error_frames;
  if (opt.filter_count == 0) return true;
  for (std::size_t i = 0; i < opt.filter_count && i < kMaxFilters; ++i) {
    const CanFilter& flt = opt.filters[i];
    if (flt.match_extended && flt.extended != f.is_extended()) continue;
    if ((f.id & flt.mask) == (flt.id & flt.mask)) return true;
  }
  return false;
}

}  // namespace tcss::hal

// SocketCanBus: the CanBus on a Linux SocketCAN interface (vcan0, can0, ...) through one
// PF_CAN/CAN_RAW socket. CAN FD enabled, non-blocking, kernel receive timestamps, error frames,
// kernel ID/mask filters, receive-overflow counting and batched receive/send (recvmmsg,
// sendmmsg). open() is init-time; every other call is real-time safe.
//
// Receive timestamps: the kernel stamps each frame when the driver hands it to the network
// stack (SO_TIMESTAMPNS), on CLOCK_REALTIME. tcss keeps time on CLOCK_MONOTONIC, so each
// receive call samples the offset realtime - monotonic (one CLOCK_REALTIME read bracketed by
// two CLOCK_MONOTONIC reads, all vDSO) and subtracts it from the kernel stamp. The result keeps
// the kernel's precision (it excludes the time the frame waited in the socket queue) and is
// wrong only by a step or slew of the realtime clock between the stamp and the read; it is
// clamped to the read time so a frame never appears to come from the future. When a frame
// carries no kernel stamp, the monotonic time of the read is used. docs/vcan-vm.md explains.
//
// Threads: one thread sends and receives on one SocketCanBus (the batch buffers are shared by
// both directions). Open two buses on the same interface for a separate rx thread.
#pragma once

#include <sys/socket.h>
#include <sys/uio.h>

#include <cstddef>
#include <cstdint>

#include "hal/can_bus.hpp"

namespace tcss::hal {

/// Why SocketCanBus::open() failed.
enum class SocketCanError : std::uint8_t {
  kOk,
  kAlreadyOpen,      ///< open() on an open bus; close() first
  kBadName,          ///< empty name or longer than IFNAMSIZ - 1
  kBadOptions,       ///< more filters than kMaxFilters
  kSocket,           ///< socket(PF_CAN, SOCK_RAW, CAN_RAW) failed (EAFNOSUPPORT: no CAN)
  kNoSuchInterface,  ///< if_nametoindex failed
  kSetOption,        ///< a setsockopt failed
  kNotFdCapable,     ///< options.fd but the interface MTU is not CANFD_MTU
  kBind,             ///< bind() failed
};

/// Printable name of an error value ("kSocket" -> "socket").
[[nodiscard]] const char* to_string(SocketCanError e) noexcept;

/// Socket-level settings beyond CanBusOptions (0 keeps the kernel default).
struct SocketCanConfig {
  int rcvbuf_bytes = 0;  ///< SO_RCVBUF; larger absorbs bursts, smaller shows overflows sooner
  int sndbuf_bytes = 0;  ///< SO_SNDBUF; bounds the frames queued for transmission
};

class SocketCanBus final : public CanBus {
 public:
  /// Frames one receive_batch/send_batch call moves at most (buffers are members: no heap).
  static constexpr std::size_t kMaxBatch = 32;

  SocketCanBus() noexcept = default;
  ~SocketCanBus() override;
  SocketCanBus(const SocketCanBus&) = delete;
  SocketCanBus& operator=(const SocketCanBus&) = delete;

  /// Init-time. Opens a CAN_RAW socket bound to interface `ifname` with `options` applied. On
  /// failure the bus stays closed, last_errno() holds errno (0 for argument errors) and
  /// error_message() a sentence naming the call, the errno and what to do.
  [[nodiscard]] SocketCanError open(const char* ifname, const CanBusOptions& options,
                                    const SocketCanConfig& config = {}) noexcept;
  /// Closes the socket (idempotent). Statistics are kept.
  void close() noexcept;
  [[nodiscard]] bool is_open() const noexcept { return fd_ >= 0; }

  /// @rt_safe One frame; kEmpty when the kernel queue is full (ENOBUFS/EAGAIN, counted in
  /// tx_full), kError on an invalid frame (EINVAL), a closed bus (EBADF) or a bus error.
  [[nodiscard]] IoResult try_send(const CanFrame& frame) noexcept override;
  /// @rt_safe One frame with t_rx_ns on CLOCK_MONOTONIC; error frames come with kFlagError
  /// (id = CAN_ERR_* class bits) and are counted; own frames with kFlagEcho.
  [[nodiscard]] IoResult try_receive(CanFrame& frame) noexcept override;

  /// @rt_safe Drains up to min(max, kMaxBatch) pending frames with one recvmmsg call; `got`
  /// receives the count. kOk when got > 0, kEmpty when nothing was pending, kError otherwise.
  [[nodiscard]] IoResult receive_batch(CanFrame* frames, std::size_t max,
                                       std::size_t& got) noexcept;
  /// @rt_safe Sends up to min(n, kMaxBatch) frames with one sendmmsg call; `sent` receives how
  /// many left. kOk when all went, kEmpty when the queue filled first (sent may be > 0),
  /// kError on an invalid frame (nothing sent) or a bus error.
  [[nodiscard]] IoResult send_batch(const CanFrame* frames, std::size_t n,
                                    std::size_t& sent) noexcept;

  [[nodiscard]] int poll_fd() const noexcept override { return fd_; }
  [[nodiscard]] const CanBusStats& stats() const noexcept override { return stats_; }
  [[nodiscard]] const char* name() const noexcept override { return name_; }
  [[nodiscard]] int last_errno() const noexcept override { return last_errno_; }
  /// The sentence describing the last open() failure ("" after a successful open).
  [[nodiscard]] const char* error_message() const noexcept { return message_; }
  /// Frames delivered without a kernel timestamp (t_rx_ns fell back to the read time).
  [[nodiscard]] std::uint64_t frames_without_kernel_stamp() const noexcept { return no_stamp_; }
  /// @rt_safe realtime − monotonic for converting kernel stamps, sampled now; a sample whose
  /// monotonic bracket is loose (the thread was preempted between the clock reads) is not
  /// taken unless the kept one is over a second old. Sets now_ns (monotonic).
  [[nodiscard]] std::int64_t stamp_offset(std::int64_t& now_ns) noexcept;

 private:
  // Raw buffer of one frame as the kernel moves it (struct canfd_frame, 72 bytes) plus its
  // control messages (timestamp, overflow counter).
  struct alignas(8) Slot {
    unsigned char frame[72];
    alignas(8) unsigned char control[128];
  };

  SocketCanError fail(SocketCanError e, int err, const char* what, const char* hint) noexcept;
  void prepare_rx(std::size_t i) noexcept;
  // Converts slot i (nbytes read, msg flags) into `out`; false when the frame is malformed.
  [[nodiscard]] bool decode_rx(std::size_t i, std::size_t nbytes, int msg_flags,
                               std::int64_t offset_ns, std::int64_t now_ns, CanFrame& out) noexcept;
  // Encodes `in` into slot i; returns the byte count, 0 when the frame is invalid.
  [[nodiscard]] std::size_t encode_tx(std::size_t i, const CanFrame& in) noexcept;
  void record_rx_error(int err) noexcept;
  [[nodiscard]] IoResult classify_tx_error(int err) noexcept;

  int fd_ = -1;
  CanBusOptions options_{};
  std::uint32_t last_ovfl_ = 0;  // last SO_RXQ_OVFL value (kernel counter, wraps at 2^32)
  int last_errno_ = 0;
  std::uint64_t no_stamp_ = 0;
  /// The kernel stamps on CLOCK_REALTIME; realtime − monotonic as last sampled with a tight
  /// bracket (stamp_offset()), and the last stamp handed out (stamps never go backwards).
  std::int64_t offset_ns_ = 0;
  std::int64_t offset_at_ns_ = 0;
  std::int64_t last_rx_ns_ = 0;
  CanBusStats stats_{};
  char name_[16] = {};
  char message_[256] = {};

  Slot slots_[kMaxBatch]{};
  iovec iov_[kMaxBatch]{};
  mmsghdr msgs_[kMaxBatch]{};
};

}  // namespace tcss::hal

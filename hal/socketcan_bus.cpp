// SocketCanBus implementation; see socketcan_bus.hpp for the contract and the timestamp method.
#include "hal/socketcan_bus.hpp"

#include <errno.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <linux/net_tstamp.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <time.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>

namespace tcss::hal {
namespace {

static_assert(sizeof(canfd_frame) == 72, "slot frame buffer holds one canfd_frame");
static_assert(sizeof(can_frame) == CAN_MTU && sizeof(canfd_frame) == CANFD_MTU);

constexpr std::int64_t kNsPerS = 1'000'000'000;

// Marks a canfd_frame as FD in its flags (Linux 6.x sets it on every FD frame; older kernels
// ignore it). Older headers lack the name.
#ifdef CANFD_FDF
constexpr std::uint8_t kCanFdFdf = CANFD_FDF;
#else
constexpr std::uint8_t kCanFdFdf = 0x04;
#endif

std::int64_t to_ns(const timespec& ts) noexcept {
  return static_cast<std::int64_t>(ts.tv_sec) * kNsPerS + ts.tv_nsec;
}

/// @rt_safe realtime - monotonic, sampled now (the realtime read bracketed by two monotonic
/// reads; the midpoint is taken as its monotonic instant). Also returns the monotonic time and
/// the bracket's width, the sample's uncertainty.
std::int64_t realtime_offset_ns(std::int64_t& now_mono_ns, std::int64_t& bracket_ns) noexcept {
  timespec m0{}, rt{}, m1{};
  clock_gettime(CLOCK_MONOTONIC, &m0);
  clock_gettime(CLOCK_REALTIME, &rt);
  clock_gettime(CLOCK_MONOTONIC, &m1);
  const std::int64_t a = to_ns(m0);
  const std::int64_t b = to_ns(m1);
  now_mono_ns = b;
  bracket_ns = b - a;
  return to_ns(rt) - (a + (b - a) / 2);
}

/// A sample of the clock offset is taken when its bracket is at most this wide.
constexpr std::int64_t kTightBracketNs = 20'000;

/// Symbolic name of the errnos open() can meet, for the error sentence.
const char* errno_name(int err) noexcept {
  switch (err) {
    case EAFNOSUPPORT:
      return "EAFNOSUPPORT";
    case EPROTONOSUPPORT:
      return "EPROTONOSUPPORT";
    case EPERM:
      return "EPERM";
    case EACCES:
      return "EACCES";
    case ENODEV:
      return "ENODEV";
    case ENXIO:
      return "ENXIO";
    case EINVAL:
      return "EINVAL";
    case ENOPROTOOPT:
      return "ENOPROTOOPT";
    case EMFILE:
      return "EMFILE";
    case ENFILE:
      return "ENFILE";
    case ENOMEM:
      return "ENOMEM";
    case ENOBUFS:
      return "ENOBUFS";
    case ENETDOWN:
      return "ENETDOWN";
    default:
      return "errno";
  }
}

}  // namespace

const char* to_string(SocketCanError e) noexcept {
  switch (e) {
    case SocketCanError::kOk:
      return "ok";
    case SocketCanError::kAlreadyOpen:
      return "already open";
    case SocketCanError::kBadName:
      return "bad interface name";
    case SocketCanError::kBadOptions:
      return "bad options";
    case SocketCanError::kSocket:
      return "socket";
    case SocketCanError::kNoSuchInterface:
      return "no such interface";
    case SocketCanError::kSetOption:
      return "setsockopt";
    case SocketCanError::kNotFdCapable:
      return "not CAN FD capable";
    case SocketCanError::kBind:
      return "bind";
  }
  return "unknown";
}

SocketCanBus::~SocketCanBus() {
  close();
}

void SocketCanBus::close() noexcept {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

SocketCanError SocketCanBus::fail(SocketCanError e, int err, const char* what,
                                  const char* hint) noexcept {
  last_errno_ = err;
  if (err != 0) {
    std::snprintf(message_, sizeof(message_), "%s: %s failed: %s (%s %d); %s",
                  name_[0] != 0 ? name_ : "(no name)", what, std::strerror(err), errno_name(err),
                  err, hint);
  } else {
    std::snprintf(message_, sizeof(message_), "%s: %s; %s", name_[0] != 0 ? name_ : "(no name)",
                  what, hint);
  }
  close();
  return e;
}

SocketCanError SocketCanBus::open(const char* ifname, const CanBusOptions& options,
                                  const SocketCanConfig& config) noexcept {
  message_[0] = '\0';
  if (fd_ >= 0) {
    last_errno_ = 0;
    std::snprintf(message_, sizeof(message_), "%s: the bus is already open; close() it first",
                  name_);
    return SocketCanError::kAlreadyOpen;
  }
  name_[0] = '\0';
  const std::size_t len = ifname != nullptr ? std::strlen(ifname) : 0;
  if (len == 0 || len >= IFNAMSIZ || len >= sizeof(name_)) {
    return fail(SocketCanError::kBadName, 0, "the interface name is empty or too long",
                "give a name of 1 to 15 characters such as vcan0");
  }
  std::memcpy(name_, ifname, len + 1);
  if (options.filter_count > kMaxFilters) {
    return fail(SocketCanError::kBadOptions, 0, "more filters than kMaxFilters (16)",
                "merge filters with wider masks");
  }
  options_ = options;

  fd_ = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd_ < 0) {
    const int err = errno;
    return fail(SocketCanError::kSocket, err, "socket(PF_CAN, SOCK_RAW, CAN_RAW)",
                err == EAFNOSUPPORT || err == EPROTONOSUPPORT
                    ? "this kernel has no SocketCAN: load it (modprobe can-raw vcan) or run "
                      "tcss on the sim transport"
                    : "check the process limits and permissions");
  }

  const unsigned int index = if_nametoindex(name_);
  if (index == 0) {
    const int err = errno;
    return fail(SocketCanError::kNoSuchInterface, err, "if_nametoindex",
                "create the interface first (ip link add dev vcan0 type vcan; ip link set "
                "vcan0 up)");
  }

  const int one = 1;
  const int zero = 0;
  auto set = [this](int level, int opt, const void* val, socklen_t n) noexcept {
    return ::setsockopt(fd_, level, opt, val, n) == 0;
  };
  if (options.fd && !set(SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &one, sizeof(one))) {
    return fail(SocketCanError::kSetOption, errno, "setsockopt(CAN_RAW_FD_FRAMES)",
                "this kernel lacks CAN FD support; open with options.fd = false");
  }
  const int* own = options.receive_own ? &one : &zero;
  if (!set(SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, own, sizeof(int))) {
    return fail(SocketCanError::kSetOption, errno, "setsockopt(CAN_RAW_RECV_OWN_MSGS)",
                "the kernel's CAN_RAW is too old");
  }
  const can_err_mask_t err_mask = options.error_frames ? CAN_ERR_MASK : 0;
  if (!set(SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof(err_mask))) {
    return fail(SocketCanError::kSetOption, errno, "setsockopt(CAN_RAW_ERR_FILTER)",
                "open with options.error_frames = false");
  }
  if (!options.rx_enabled) {
    // A send-only handle: an empty filter list makes the kernel deliver nothing to it.
    if (!set(SOL_CAN_RAW, CAN_RAW_FILTER, nullptr, 0)) {
      return fail(SocketCanError::kSetOption, errno, "setsockopt(CAN_RAW_FILTER, none)",
                  "the kernel's CAN_RAW is too old");
    }
  } else if (options.filter_count > 0) {
    can_filter filters[kMaxFilters]{};
    for (std::size_t i = 0; i < options.filter_count; ++i) {
      const CanFilter& f = options.filters[i];
      // Same semantics as passes_filters(): ID bits under the mask, the EFF flag only when
      // match_extended asks for it; RTR frames pass like data frames.
      filters[i].can_id = (f.id & CAN_EFF_MASK) | (f.extended ? CAN_EFF_FLAG : 0u);
      filters[i].can_mask = (f.mask & CAN_EFF_MASK) | (f.match_extended ? CAN_EFF_FLAG : 0u);
    }
    if (!set(SOL_CAN_RAW, CAN_RAW_FILTER, filters,
             static_cast<socklen_t>(sizeof(can_filter) * options.filter_count))) {
      return fail(SocketCanError::kSetOption, errno, "setsockopt(CAN_RAW_FILTER)",
                  "check the filter list");
    }
  }
  if (!set(SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof(one))) {
    return fail(SocketCanError::kSetOption, errno, "setsockopt(SO_TIMESTAMPNS)",
                "the kernel cannot stamp received frames");
  }
  if (!set(SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof(one))) {
    return fail(SocketCanError::kSetOption, errno, "setsockopt(SO_RXQ_OVFL)",
                "the kernel cannot report receive overflows");
  }
  if (config.rcvbuf_bytes > 0 &&
      !set(SOL_SOCKET, SO_RCVBUF, &config.rcvbuf_bytes, sizeof(config.rcvbuf_bytes))) {
    return fail(SocketCanError::kSetOption, errno, "setsockopt(SO_RCVBUF)",
                "use a smaller receive buffer or raise net.core.rmem_max");
  }
  if (config.sndbuf_bytes > 0 &&
      !set(SOL_SOCKET, SO_SNDBUF, &config.sndbuf_bytes, sizeof(config.sndbuf_bytes))) {
    return fail(SocketCanError::kSetOption, errno, "setsockopt(SO_SNDBUF)",
                "use a smaller send buffer or raise net.core.wmem_max");
  }

  if (options.fd) {
    ifreq ifr{};
    std::memcpy(ifr.ifr_name, name_, len + 1);
    if (::ioctl(fd_, SIOCGIFMTU, &ifr) != 0) {
      return fail(SocketCanError::kNoSuchInterface, errno, "ioctl(SIOCGIFMTU)",
                  "check that the interface exists");
    }
    if (ifr.ifr_mtu != static_cast<int>(CANFD_MTU)) {
      return fail(SocketCanError::kNotFdCapable, 0,
                  "options.fd is set but the interface MTU is not 72 (CANFD_MTU)",
                  "set it with ip link set dev <if> mtu 72, or open with options.fd = false");
    }
  }

  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(index);
  if (::bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) {
    return fail(SocketCanError::kBind, errno, "bind", "check that the interface is a CAN device");
  }

  for (std::size_t i = 0; i < kMaxBatch; ++i)
    prepare_rx(i);
  last_ovfl_ = 0;
  last_errno_ = 0;
  return SocketCanError::kOk;
}

void SocketCanBus::prepare_rx(std::size_t i) noexcept {
  iov_[i].iov_base = slots_[i].frame;
  iov_[i].iov_len = sizeof(slots_[i].frame);
  msghdr& h = msgs_[i].msg_hdr;
  h.msg_name = nullptr;
  h.msg_namelen = 0;
  h.msg_iov = &iov_[i];
  h.msg_iovlen = 1;
  h.msg_control = slots_[i].control;
  h.msg_controllen = sizeof(slots_[i].control);
  h.msg_flags = 0;
  msgs_[i].msg_len = 0;
}

bool SocketCanBus::decode_rx(std::size_t i, std::size_t nbytes, int msg_flags,
                             std::int64_t offset_ns, std::int64_t now_ns, CanFrame& out) noexcept {
  // Control messages first: the overflow counter arrives with any frame.
  msghdr& h = msgs_[i].msg_hdr;
  std::int64_t stamp_ns = -1;
  for (cmsghdr* c = CMSG_FIRSTHDR(&h); c != nullptr; c = CMSG_NXTHDR(&h, c)) {
    if (c->cmsg_level != SOL_SOCKET) continue;
    if (c->cmsg_type == SCM_TIMESTAMPNS && c->cmsg_len >= CMSG_LEN(sizeof(timespec))) {
      timespec ts{};
      std::memcpy(&ts, CMSG_DATA(c), sizeof(ts));
      stamp_ns = to_ns(ts);
    } else if (c->cmsg_type == SO_RXQ_OVFL && c->cmsg_len >= CMSG_LEN(sizeof(std::uint32_t))) {
      std::uint32_t drops = 0;
      std::memcpy(&drops, CMSG_DATA(c), sizeof(drops));
      stats_.rx_overflows += static_cast<std::uint32_t>(drops - last_ovfl_);  // wraps
      last_ovfl_ = drops;
    }
  }

  if (nbytes != CAN_MTU && nbytes != CANFD_MTU) return false;
  canfd_frame raw{};
  std::memcpy(&raw, slots_[i].frame, nbytes);
  const bool fd = nbytes == CANFD_MTU;
  if (raw.len > (fd ? kCanFdMaxDlen : kCanMaxDlen)) return false;

  out.flags = 0;
  out.reserved[0] = 0;
  out.reserved[1] = 0;
  if ((raw.can_id & CAN_ERR_FLAG) != 0) {
    out.flags |= kFlagError;
    out.id = raw.can_id & CAN_ERR_MASK;
    ++stats_.error_frames;
    stats_.last_error_class = out.id;
  } else if ((raw.can_id & CAN_EFF_FLAG) != 0) {
    out.flags |= kFlagExtended;
    out.id = raw.can_id & CAN_EFF_MASK;
  } else {
    out.id = raw.can_id & CAN_SFF_MASK;
  }
  if (!fd && (raw.can_id & CAN_RTR_FLAG) != 0) out.flags |= kFlagRtr;
  if (fd) {
    out.flags |= kFlagFd;
    if ((raw.flags & CANFD_BRS) != 0) out.flags |= kFlagBrs;
    if ((raw.flags & CANFD_ESI) != 0) out.flags |= kFlagEsi;
  }
  if ((msg_flags & MSG_CONFIRM) != 0) out.flags |= kFlagEcho;
  out.len = raw.len;
  std::memcpy(out.data.data(), raw.data, raw.len);
  if (raw.len < kCanFdMaxDlen) std::memset(out.data.data() + raw.len, 0, kCanFdMaxDlen - raw.len);

  if (stamp_ns > 0) {
    const std::int64_t mono = stamp_ns - offset_ns;
    out.t_rx_ns = mono < now_ns ? mono : now_ns;
  } else {
    out.t_rx_ns = now_ns;
    ++no_stamp_;
  }
  // Frames leave a socket in the order they arrived: their times never go backwards, whatever
  // an update of the clock offset did.
  if (out.t_rx_ns < last_rx_ns_) out.t_rx_ns = last_rx_ns_;
  last_rx_ns_ = out.t_rx_ns;
  ++stats_.rx_frames;
  return true;
}

void SocketCanBus::record_rx_error(int err) noexcept {
  last_errno_ = err;
  ++stats_.rx_errors;
}

std::int64_t SocketCanBus::stamp_offset(std::int64_t& now_ns) noexcept {
  std::int64_t bracket = 0;
  const std::int64_t sample = realtime_offset_ns(now_ns, bracket);
  // A preempted read (a loaded machine, a virtual CPU descheduled) puts the midpoint off by up
  // to half the bracket, and converted stamps would jump back and forth between receives.
  if (bracket <= kTightBracketNs || offset_at_ns_ == 0 || now_ns - offset_at_ns_ > kNsPerS) {
    offset_ns_ = sample;
    offset_at_ns_ = now_ns;
  }
  return offset_ns_;
}

IoResult SocketCanBus::try_receive(CanFrame& frame) noexcept {
  if (fd_ < 0) {
    record_rx_error(EBADF);
    return IoResult::kError;
  }
  // A bounded loop: a malformed datagram is counted and skipped, at most kMaxBatch of them.
  for (std::size_t attempt = 0; attempt < kMaxBatch; ++attempt) {
    prepare_rx(0);
    const ssize_t n = ::recvmsg(fd_, &msgs_[0].msg_hdr, MSG_DONTWAIT);
    if (n < 0) {
      const int err = errno;
      if (err == EAGAIN || err == EWOULDBLOCK || err == EINTR) return IoResult::kEmpty;
      record_rx_error(err);
      return IoResult::kError;
    }
    std::int64_t now_ns = 0;
    const std::int64_t offset_ns = stamp_offset(now_ns);
    if (decode_rx(0, static_cast<std::size_t>(n), msgs_[0].msg_hdr.msg_flags, offset_ns, now_ns,
                  frame)) {
      return IoResult::kOk;
    }
    record_rx_error(EBADMSG);
  }
  return IoResult::kEmpty;
}

IoResult SocketCanBus::receive_batch(CanFrame* frames, std::size_t max, std::size_t& got) noexcept {
  got = 0;
  if (fd_ < 0) {
    record_rx_error(EBADF);
    return IoResult::kError;
  }
  const std::size_t n = max < kMaxBatch ? max : kMaxBatch;
  if (n == 0 || frames == nullptr) return IoResult::kEmpty;
  for (std::size_t i = 0; i < n; ++i)
    prepare_rx(i);
  const int r = ::recvmmsg(fd_, msgs_, static_cast<unsigned int>(n), MSG_DONTWAIT, nullptr);
  if (r < 0) {
    const int err = errno;
    if (err == EAGAIN || err == EWOULDBLOCK || err == EINTR) return IoResult::kEmpty;
    record_rx_error(err);
    return IoResult::kError;
  }
  std::int64_t now_ns = 0;
  const std::int64_t offset_ns = stamp_offset(now_ns);
  for (int i = 0; i < r; ++i) {
    const auto k = static_cast<std::size_t>(i);
    if (decode_rx(k, msgs_[k].msg_len, msgs_[k].msg_hdr.msg_flags, offset_ns, now_ns,
                  frames[got])) {
      ++got;
    } else {
      record_rx_error(EBADMSG);
    }
  }
  return got > 0 ? IoResult::kOk : IoResult::kEmpty;
}

std::size_t SocketCanBus::encode_tx(std::size_t i, const CanFrame& in) noexcept {
  const bool fd = in.is_fd();
  if (fd && (!options_.fd || !valid_fd_len(in.len))) return 0;
  if (!fd && in.len > kCanMaxDlen) return 0;
  canfd_frame raw{};
  if (in.is_error()) {
    raw.can_id = (in.id & CAN_ERR_MASK) | CAN_ERR_FLAG;
  } else if (in.is_extended()) {
    if (in.id > CAN_EFF_MASK) return 0;
    raw.can_id = in.id | CAN_EFF_FLAG;
  } else {
    if (in.id > CAN_SFF_MASK) return 0;
    raw.can_id = in.id;
  }
  if (!fd && (in.flags & kFlagRtr) != 0) raw.can_id |= CAN_RTR_FLAG;
  raw.len = in.len;
  if (fd) {
    raw.flags |= kCanFdFdf;
    if ((in.flags & kFlagBrs) != 0) raw.flags |= CANFD_BRS;
    if ((in.flags & kFlagEsi) != 0) raw.flags |= CANFD_ESI;
  }
  std::memcpy(raw.data, in.data.data(), in.len);
  const std::size_t bytes = fd ? CANFD_MTU : CAN_MTU;
  std::memcpy(slots_[i].frame, &raw, bytes);
  return bytes;
}

IoResult SocketCanBus::classify_tx_error(int err) noexcept {
  if (err == ENOBUFS || err == EAGAIN || err == EWOULDBLOCK) {
    ++stats_.tx_full;
    return IoResult::kEmpty;
  }
  last_errno_ = err;
  ++stats_.tx_errors;
  return IoResult::kError;
}

IoResult SocketCanBus::try_send(const CanFrame& frame) noexcept {
  if (fd_ < 0) {
    last_errno_ = EBADF;
    ++stats_.tx_errors;
    return IoResult::kError;
  }
  const std::size_t bytes = encode_tx(0, frame);
  if (bytes == 0) {
    last_errno_ = EINVAL;
    ++stats_.tx_errors;
    return IoResult::kError;
  }
  const ssize_t n = ::send(fd_, slots_[0].frame, bytes, MSG_DONTWAIT);
  if (n < 0) return classify_tx_error(errno);
  if (static_cast<std::size_t>(n) != bytes) {
    last_errno_ = EIO;
    ++stats_.tx_errors;
    return IoResult::kError;
  }
  ++stats_.tx_frames;
  return IoResult::kOk;
}

IoResult SocketCanBus::send_batch(const CanFrame* frames, std::size_t n,
                                  std::size_t& sent) noexcept {
  sent = 0;
  if (fd_ < 0) {
    last_errno_ = EBADF;
    ++stats_.tx_errors;
    return IoResult::kError;
  }
  const std::size_t count = n < kMaxBatch ? n : kMaxBatch;
  if (count == 0 || frames == nullptr) return IoResult::kOk;
  for (std::size_t i = 0; i < count; ++i) {
    const std::size_t bytes = encode_tx(i, frames[i]);
    if (bytes == 0) {
      last_errno_ = EINVAL;
      ++stats_.tx_errors;
      return IoResult::kError;
    }
    iov_[i].iov_base = slots_[i].frame;
    iov_[i].iov_len = bytes;
    msghdr& h = msgs_[i].msg_hdr;
    h = msghdr{};
    h.msg_iov = &iov_[i];
    h.msg_iovlen = 1;
    msgs_[i].msg_len = 0;
  }
  const int r = ::sendmmsg(fd_, msgs_, static_cast<unsigned int>(count), MSG_DONTWAIT);
  if (r < 0) return classify_tx_error(errno);
  sent = static_cast<std::size_t>(r);
  stats_.tx_frames += sent;
  if (sent == count) return IoResult::kOk;
  // sendmmsg stops at the first failing message without reporting why; probe it with a
  // plain send so a full queue and a bus error are told apart.
  const ssize_t one = ::send(fd_, slots_[sent].frame, iov_[sent].iov_len, MSG_DONTWAIT);
  if (one < 0) return classify_tx_error(errno);
  ++sent;
  ++stats_.tx_frames;
  return sent == count ? IoResult::kOk : IoResult::kEmpty;
}

}  // namespace tcss::hal

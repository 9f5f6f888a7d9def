// socketcan_selftest: checks SocketCanBus against a real kernel's vcan interfaces. Runs inside
// the test VM (tests/vm/run-vcan-tests.sh) or on any machine with vcan0 and vcan1 up; prints one
// "TCSS-RESULT socketcan.<name> PASS|FAIL|SKIP <detail>" line per check and exits non-zero when
// any check failed.
//
//   socketcan_selftest [IF_A] [IF_B] [IF_C]
// IF_A (vcan0) carries the functional checks, IF_B (vcan1) the burst into a slow reader, and
// IF_C, when given, must be throttled by a small qdisc (the VM uses tbf) so sends meet ENOBUFS.
#include <errno.h>
#include <linux/can/error.h>
#include <net/if.h>
#include <poll.h>
#include <time.h>

#include <cstdarg>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>

#include "hal/socketcan_bus.hpp"

namespace {

using tcss::hal::CanBusOptions;
using tcss::hal::CanFrame;
using tcss::hal::IoResult;
using tcss::hal::SocketCanBus;
using tcss::hal::SocketCanConfig;
using tcss::hal::SocketCanError;

int g_failures = 0;

void result(const char* name, const char* status, const char* fmt, ...) {
  char detail[256];
  va_list ap;
  va_start(ap, fmt);
  std::vsnprintf(detail, sizeof(detail), fmt, ap);
  va_end(ap);
  std::printf("TCSS-RESULT socketcan.%s %s %s\n", name, status, detail);
  std::fflush(stdout);
  if (std::strcmp(status, "FAIL") == 0) ++g_failures;
}

/// Collects the first failed expectation of a check, so each check prints one line.
struct Check {
  explicit Check(const char* n) : name(n) {}
  const char* name;
  std::string why;
  bool expect(bool ok, const char* what) {
    if (!ok && why.empty()) why = what;
    return ok;
  }
  void report(const char* pass_detail = "ok") const {
    if (why.empty()) {
      result(name, "PASS", "%s", pass_detail);
    } else {
      result(name, "FAIL", "%s", why.c_str());
    }
  }
};

std::int64_t now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

void sleep_ms(int ms) {
  timespec ts{ms / 1000, static_cast<long>(ms % 1000) * 1'000'000};
  nanosleep(&ts, nullptr);
}

/// Waits up to timeout_ms for one frame.
IoResult recv_wait(SocketCanBus& bus, CanFrame& f, int timeout_ms = 200) {
  IoResult r = bus.try_receive(f);
  if (r != IoResult::kEmpty) return r;
  pollfd p{bus.poll_fd(), POLLIN, 0};
  if (::poll(&p, 1, timeout_ms) <= 0) return IoResult::kEmpty;
  return bus.try_receive(f);
}

/// Reads everything pending; returns the count.
std::size_t drain(SocketCanBus& bus) {
  std::size_t n = 0;
  CanFrame f;
  CanFrame batch[SocketCanBus::kMaxBatch];
  for (int guard = 0; guard < 100000; ++guard) {
    std::size_t got = 0;
    if (bus.receive_batch(batch, SocketCanBus::kMaxBatch, got) != IoResult::kOk) {
      if (recv_wait(bus, f, 20) != IoResult::kOk) break;
      got = 1;
    }
    n += got;
  }
  return n;
}

CanFrame make_frame(std::uint32_t id, std::uint8_t len, std::uint8_t flags, std::uint8_t seed) {
  CanFrame f;
  f.id = id;
  f.len = len;
  f.flags = flags;
  for (std::uint8_t i = 0; i < len; ++i)
    f.data[i] = static_cast<std::uint8_t>(seed + i * 7);
  return f;
}

bool open_ok(Check& c, SocketCanBus& bus, const char* ifname, const CanBusOptions& opt,
             const SocketCanConfig& cfg = {}) {
  const SocketCanError e = bus.open(ifname, opt, cfg);
  if (e != SocketCanError::kOk) {
    std::printf("# open %s: %s\n", ifname, bus.error_message());
    c.expect(false, "open failed");
    return false;
  }
  return true;
}

void test_open_errors(const char* if_a) {
  Check c("open_errors");
  SocketCanBus bus;
  const SocketCanError missing = bus.open("nosuchcan9", CanBusOptions{});
  c.expect(missing == SocketCanError::kNoSuchInterface, "missing interface not reported");
  c.expect(bus.last_errno() != 0, "missing interface without errno");
  c.expect(std::strstr(bus.error_message(), "nosuchcan9") != nullptr, "message lacks the name");
  c.expect(!bus.is_open(), "bus open after a failure");
  c.expect(bus.open("a_name_longer_than_ifnamsiz", CanBusOptions{}) == SocketCanError::kBadName,
           "long name accepted");
  CanFrame f;
  c.expect(bus.try_send(f) == IoResult::kError && bus.last_errno() == EBADF,
           "send on a closed bus is not EBADF");
  c.expect(bus.try_receive(f) == IoResult::kError, "receive on a closed bus is not kError");
  c.expect(bus.open(if_a, CanBusOptions{}) == SocketCanError::kOk, "open after failures");
  c.expect(bus.open(if_a, CanBusOptions{}) == SocketCanError::kAlreadyOpen,
           "second open not refused");
  c.report();
}

void test_not_fd_capable() {
  // The guest creates vcan16 with MTU 16 (classical only).
  constexpr const char* kIf = "vcan16";
  if (if_nametoindex(kIf) == 0) {
    result("not_fd_capable", "SKIP", "no %s interface (MTU 16) to try", kIf);
    return;
  }
  Check c("not_fd_capable");
  SocketCanBus bus;
  c.expect(bus.open(kIf, CanBusOptions{}) == SocketCanError::kNotFdCapable,
           "FD open on an MTU-16 interface not refused");
  c.expect(std::strstr(bus.error_message(), "mtu 72") != nullptr, "message lacks the fix");
  c.expect(!bus.is_open(), "bus left open");
  CanBusOptions classic{};
  classic.fd = false;
  c.expect(bus.open(kIf, classic) == SocketCanError::kOk, "classical open refused");
  c.report("FD open refused with a hint, classical open accepted");
}

void test_classical_and_fd(const char* if_a) {
  Check c("classical_fd");
  SocketCanBus a, b;
  if (!open_ok(c, a, if_a, CanBusOptions{}) || !open_ok(c, b, if_a, CanBusOptions{})) {
    c.report();
    return;
  }
  const CanFrame sent[] = {
      make_frame(0x123, 4, 0, 0xDE),
      make_frame(0x456, 64, tcss::hal::kFlagFd | tcss::hal::kFlagBrs, 1),
      make_frame(0x1ABCDEF0, 8, tcss::hal::kFlagExtended, 9),
      make_frame(0x7FF, 12, tcss::hal::kFlagFd | tcss::hal::kFlagEsi, 3),
      make_frame(0x321, 0, tcss::hal::kFlagRtr, 0),
  };
  for (const CanFrame& s : sent) {
    c.expect(a.try_send(s) == IoResult::kOk, "try_send failed");
    CanFrame r;
    if (!c.expect(recv_wait(b, r) == IoResult::kOk, "frame not received")) continue;
    c.expect(r.same_content(s), "received content differs");
    c.expect((r.flags & tcss::hal::kFlagEcho) == 0, "echo flag on another socket's frame");
  }
  CanFrame own;
  c.expect(recv_wait(a, own, 50) == IoResult::kEmpty, "sender received its own frame");
  c.expect(a.stats().tx_frames == 5 && b.stats().rx_frames == 5, "counters wrong");
  c.report("5 frames (classical, FD+BRS, extended, FD+ESI, RTR) round trip");
}

void test_own_echo(const char* if_a) {
  Check c("own_echo");
  SocketCanBus echo, other;
  CanBusOptions own{};
  own.receive_own = true;
  if (!open_ok(c, echo, if_a, own) || !open_ok(c, other, if_a, CanBusOptions{})) {
    c.report();
    return;
  }
  const CanFrame s = make_frame(0x42, 8, tcss::hal::kFlagFd, 5);
  c.expect(echo.try_send(s) == IoResult::kOk, "send failed");
  CanFrame r;
  c.expect(recv_wait(echo, r) == IoResult::kOk, "own frame not echoed with receive_own");
  c.expect((r.flags & tcss::hal::kFlagEcho) != 0, "echoed frame lacks kFlagEcho");
  c.expect(r.same_content(s), "echoed content differs");
  c.expect(recv_wait(other, r) == IoResult::kOk, "other socket missed the frame");
  c.expect((r.flags & tcss::hal::kFlagEcho) == 0, "other socket sees kFlagEcho");
  c.report();
}

void test_filters(const char* if_a) {
  Check c("filters");
  SocketCanBus tx, range, std_only;
  CanBusOptions o1{};
  o1.filter_count = 1;
  o1.filters[0] = {0x100, 0x700, false, false};  // 0x100..0x1FF, standard or extended
  CanBusOptions o2{};
  o2.filter_count = 2;
  o2.filters[0] = {0x123, 0x7FF, false, true};           // standard 0x123 only
  o2.filters[1] = {0x18FF0000, 0x1FFF0000, true, true};  // extended 0x18FFxxxx
  if (!open_ok(c, tx, if_a, CanBusOptions{}) || !open_ok(c, range, if_a, o1) ||
      !open_ok(c, std_only, if_a, o2)) {
    c.report();
    return;
  }
  const CanFrame frames[] = {
      make_frame(0x123, 1, 0, 1),                              // range yes, std_only yes
      make_frame(0x223, 1, 0, 2),                              // no, no
      make_frame(0x123, 1, tcss::hal::kFlagExtended, 3),       // range yes, std_only no
      make_frame(0x18FF1234, 2, tcss::hal::kFlagExtended, 4),  // range no (0x234), yes
      make_frame(0x1FF, 1, tcss::hal::kFlagFd, 5),             // range yes, std_only no
  };
  for (const CanFrame& f : frames)
    c.expect(tx.try_send(f) == IoResult::kOk, "send failed");
  std::uint8_t got_range[8] = {}, got_std[8] = {};
  std::size_t n_range = 0, n_std = 0;
  CanFrame r;
  while (recv_wait(range, r, 50) == IoResult::kOk && n_range < 8)
    got_range[n_range++] = r.data[0];
  while (recv_wait(std_only, r, 50) == IoResult::kOk && n_std < 8)
    got_std[n_std++] = r.data[0];
  c.expect(n_range == 3 && got_range[0] == 1 && got_range[1] == 3 && got_range[2] == 5,
           "ID/mask filter passed the wrong frames");
  c.expect(n_std == 2 && got_std[0] == 1 && got_std[1] == 4,
           "extended-matching filter passed the wrong frames");
  char d[96];
  std::snprintf(d, sizeof(d), "range filter passed %zu of 5, exact filters %zu of 5", n_range,
                n_std);
  c.report(d);
}

void test_timestamps(const char* if_a) {
  Check c("timestamps");
  SocketCanBus a, b;
  if (!open_ok(c, a, if_a, CanBusOptions{}) || !open_ok(c, b, if_a, CanBusOptions{})) {
    c.report();
    return;
  }
  // Frames wait 30 ms in the socket before the read: a kernel stamp shows the arrival time,
  // not the read time.
  const std::int64_t t0 = now_ns();
  for (std::uint8_t i = 0; i < 10; ++i) {
    c.expect(a.try_send(make_frame(0x10 + i, 1, 0, i)) == IoResult::kOk, "send failed");
  }
  const std::int64_t t1 = now_ns();
  sleep_ms(30);
  const std::int64_t t_read = now_ns();
  std::int64_t prev = 0;
  std::int64_t max_lag_ns = 0;
  for (int i = 0; i < 10; ++i) {
    CanFrame r;
    if (!c.expect(recv_wait(b, r) == IoResult::kOk, "frame missing")) break;
    c.expect(r.t_rx_ns >= t0 - 2'000'000, "stamp before the send (beyond 2 ms tolerance)");
    c.expect(r.t_rx_ns <= t1 + 2'000'000, "stamp after the send: read time, not kernel time");
    c.expect(r.t_rx_ns >= prev, "stamps not monotonic");
    prev = r.t_rx_ns;
    if (r.t_rx_ns - t0 > max_lag_ns) max_lag_ns = r.t_rx_ns - t0;
  }
  c.expect(t_read - prev > 20'000'000, "stamp not earlier than the delayed read");
  c.expect(b.frames_without_kernel_stamp() == 0, "frames without kernel stamp");
  char d[128];
  std::snprintf(d, sizeof(d), "10 stamps monotonic, within %.1f us of send, %.1f ms before read",
                static_cast<double>(max_lag_ns) / 1e3, static_cast<double>(t_read - prev) / 1e6);
  c.report(d);
}

void test_error_frames(const char* if_a) {
  Check c("error_frames");
  SocketCanBus tx, subscribed, quiet;
  CanBusOptions no_err{};
  no_err.error_frames = false;
  if (!open_ok(c, tx, if_a, CanBusOptions{}) || !open_ok(c, subscribed, if_a, CanBusOptions{}) ||
      !open_ok(c, quiet, if_a, no_err)) {
    c.report();
    return;
  }
  // A raw socket may put an error frame on a vcan; it reaches only the subscribers.
  CanFrame e = make_frame(CAN_ERR_BUSOFF, 8, tcss::hal::kFlagError, 0);
  const IoResult sr = tx.try_send(e);
  if (sr != IoResult::kOk) {
    result("error_frames", "SKIP", "kernel refused to send an error frame (errno %d)",
           tx.last_errno());
    return;
  }
  CanFrame r;
  c.expect(recv_wait(subscribed, r) == IoResult::kOk, "subscriber missed the error frame");
  c.expect(r.is_error() && r.id == CAN_ERR_BUSOFF, "error frame decoded wrong");
  c.expect(subscribed.stats().error_frames == 1, "error_frames counter not 1");
  c.expect(subscribed.stats().last_error_class == CAN_ERR_BUSOFF, "last_error_class wrong");
  c.expect(recv_wait(quiet, r, 50) == IoResult::kEmpty, "unsubscribed socket got it");
  // Data frames still flow after the error frame.
  c.expect(tx.try_send(make_frame(0x55, 1, 0, 1)) == IoResult::kOk, "send after error failed");
  c.expect(recv_wait(subscribed, r) == IoResult::kOk && r.id == 0x55 && !r.is_error(),
           "data frame after error frame lost");
  c.expect(recv_wait(quiet, r) == IoResult::kOk && r.id == 0x55, "quiet socket lost data");
  c.report("bus-off error frame counted; unsubscribed socket untouched");
}

void test_classical_only_socket(const char* if_a) {
  Check c("classical_only");
  SocketCanBus fd_bus, classic;
  CanBusOptions o{};
  o.fd = false;
  if (!open_ok(c, fd_bus, if_a, CanBusOptions{}) || !open_ok(c, classic, if_a, o)) {
    c.report();
    return;
  }
  c.expect(classic.try_send(make_frame(1, 12, tcss::hal::kFlagFd, 0)) == IoResult::kError &&
               classic.last_errno() == EINVAL,
           "FD frame accepted by a classical socket");
  c.expect(fd_bus.try_send(make_frame(2, 16, tcss::hal::kFlagFd, 0)) == IoResult::kOk,
           "FD send failed");
  c.expect(fd_bus.try_send(make_frame(3, 8, 0, 0)) == IoResult::kOk, "send failed");
  CanFrame r;
  c.expect(recv_wait(classic, r) == IoResult::kOk && r.id == 3 && !r.is_fd(),
           "classical socket did not get exactly the classical frame");
  c.expect(recv_wait(classic, r, 50) == IoResult::kEmpty, "classical socket got more");
  c.expect(fd_bus.try_send(make_frame(4, 9, 0, 0)) == IoResult::kError, "len 9 accepted");
  c.expect(fd_bus.try_send(make_frame(5, 13, tcss::hal::kFlagFd, 0)) == IoResult::kError,
           "FD len 13 accepted");
  c.report();
}

void test_batch(const char* if_a) {
  Check c("batch");
  SocketCanBus a, b;
  if (!open_ok(c, a, if_a, CanBusOptions{}) || !open_ok(c, b, if_a, CanBusOptions{})) {
    c.report();
    return;
  }
  constexpr std::size_t kN = 50;
  CanFrame out[kN];
  for (std::size_t i = 0; i < kN; ++i) {
    out[i] = make_frame(static_cast<std::uint32_t>(0x200 + i), i % 2 == 0 ? 64 : 8,
                        i % 2 == 0 ? tcss::hal::kFlagFd : 0, static_cast<std::uint8_t>(i));
  }
  std::size_t sent_total = 0;
  for (int guard = 0; guard < 100 && sent_total < kN; ++guard) {
    std::size_t sent = 0;
    const IoResult r = a.send_batch(out + sent_total, kN - sent_total, sent);
    sent_total += sent;
    if (r == IoResult::kError) break;
  }
  c.expect(sent_total == kN, "send_batch did not send all 50");
  CanFrame in[kN];
  std::size_t got_total = 0;
  std::size_t calls = 0;
  pollfd p{b.poll_fd(), POLLIN, 0};
  for (int guard = 0; guard < 100 && got_total < kN; ++guard) {
    std::size_t got = 0;
    const IoResult r = b.receive_batch(in + got_total, kN - got_total, got);
    if (r == IoResult::kOk) {
      ++calls;
      c.expect(got <= SocketCanBus::kMaxBatch, "batch larger than kMaxBatch");
      got_total += got;
    } else if (r == IoResult::kEmpty) {
      ::poll(&p, 1, 50);
    } else {
      c.expect(false, "receive_batch error");
      break;
    }
  }
  c.expect(got_total == kN, "receive_batch lost frames");
  for (std::size_t i = 0; i < got_total; ++i) {
    c.expect(in[i].same_content(out[i]), "batch frame out of order or altered");
    if (i > 0) c.expect(in[i].t_rx_ns >= in[i - 1].t_rx_ns, "batch stamps not monotonic");
  }
  char d[96];
  std::snprintf(d, sizeof(d), "50 frames sent by sendmmsg, received in %zu recvmmsg calls", calls);
  c.report(d);
}

/// Informational: per-frame cost of single calls versus batches (32 frames per syscall). In
/// the VM these are emulated-CPU figures; the ratio is what shows whether batching pays.
void measure_batch_cost(const char* if_a) {
  SocketCanBus a, b;
  SocketCanConfig big{};
  big.rcvbuf_bytes = 1 << 20;
  if (a.open(if_a, CanBusOptions{}) != SocketCanError::kOk ||
      b.open(if_a, CanBusOptions{}, big) != SocketCanError::kOk) {
    return;
  }
  constexpr std::size_t kRounds = 20;
  constexpr std::size_t kN = SocketCanBus::kMaxBatch;
  CanFrame out[kN];
  CanFrame in[kN];
  for (std::size_t i = 0; i < kN; ++i)
    out[i] = make_frame(0x500, 64, tcss::hal::kFlagFd, 0);
  // The fastest of kRounds rounds of 32 frames each: the least disturbed by other load.
  constexpr std::int64_t kBig = INT64_MAX;
  std::int64_t single_tx = kBig, single_rx = kBig, batch_tx = kBig, batch_rx = kBig;
  std::size_t n_single = 0, n_batch = 0;
  auto keep_min = [](std::int64_t& best, std::int64_t t0) {
    const std::int64_t dt = now_ns() - t0;
    if (dt < best) best = dt;
  };
  for (std::size_t round = 0; round < kRounds; ++round) {
    std::int64_t t = now_ns();
    for (std::size_t i = 0; i < kN; ++i)
      (void)a.try_send(out[i]);
    keep_min(single_tx, t);
    t = now_ns();
    for (std::size_t i = 0; i < kN; ++i)
      n_single += b.try_receive(in[i]) == IoResult::kOk;
    keep_min(single_rx, t);
    std::size_t sent = 0, got = 0;
    t = now_ns();
    (void)a.send_batch(out, kN, sent);
    keep_min(batch_tx, t);
    t = now_ns();
    (void)b.receive_batch(in, kN, got);
    keep_min(batch_rx, t);
    n_batch += got;
  }
  const double n = static_cast<double>(kN);
  std::printf(
      "TCSS-INFO socketcan cost per frame (ns, best of %zu rounds of %zu): try_send %.0f, "
      "send_batch %.0f, try_receive %.0f, receive_batch %.0f (%zu+%zu frames received)\n",
      kRounds, kN, static_cast<double>(single_tx) / n, static_cast<double>(batch_tx) / n,
      static_cast<double>(single_rx) / n, static_cast<double>(batch_rx) / n, n_single, n_batch);
  std::fflush(stdout);
}

void test_overflow_and_full(const char* if_b) {
  Check c("overflow_enobufs");
  SocketCanBus tx, slow;
  SocketCanConfig small_tx{};
  small_tx.sndbuf_bytes = 1;  // the kernel rounds up to its minimum
  SocketCanConfig small_rx{};
  small_rx.rcvbuf_bytes = 1;
  if (!open_ok(c, tx, if_b, CanBusOptions{}, small_tx) ||
      !open_ok(c, slow, if_b, CanBusOptions{}, small_rx)) {
    c.report();
    return;
  }
  // A burst into a receiver that does not read: its queue overflows (SO_RXQ_OVFL). The sender
  // may meet a full queue (ENOBUFS/EAGAIN -> kEmpty, counted in tx_full); on vcan it rarely
  // does, test_tx_queue_full provokes it.
  constexpr int kBurst = 20000;
  std::uint64_t empties = 0;
  std::uint64_t oks = 0;
  for (int i = 0; i < kBurst; ++i) {
    const IoResult r =
        tx.try_send(make_frame(0x300, 64, tcss::hal::kFlagFd, static_cast<std::uint8_t>(i)));
    if (r == IoResult::kOk) {
      ++oks;
    } else if (r == IoResult::kEmpty) {
      ++empties;
    } else {
      c.expect(false, "try_send error during burst");
      break;
    }
  }
  c.expect(tx.stats().tx_full == empties, "tx_full differs from kEmpty count");
  c.expect(tx.stats().tx_frames == oks, "tx_frames differs from kOk count");
  c.expect(tx.stats().tx_errors == 0, "tx_errors during burst");
  const std::size_t read = drain(slow);
  // The overflow counter arrives with the next frame read after the drops.
  c.expect(tx.try_send(make_frame(0x301, 1, 0, 0)) == IoResult::kOk, "send after burst");
  CanFrame r;
  (void)recv_wait(slow, r);
  const std::uint64_t ovfl = slow.stats().rx_overflows;
  c.expect(ovfl > 0, "no receive overflow counted");
  c.expect(read + ovfl <= oks + 1, "more frames read + dropped than sent");
  char d[200];
  std::snprintf(d, sizeof(d),
                "burst %d: sent %llu, queue-full %llu; slow reader read %zu, overflow %llu", kBurst,
                static_cast<unsigned long long>(oks), static_cast<unsigned long long>(empties),
                read, static_cast<unsigned long long>(ovfl));
  c.report(d);
}

void test_tx_queue_full(const char* if_c) {
  if (if_c == nullptr) {
    result("tx_queue_full", "SKIP", "no throttled interface given (third argument)");
    return;
  }
  Check c("tx_queue_full");
  SocketCanBus tx;
  if (!open_ok(c, tx, if_c, CanBusOptions{})) {
    c.report();
    return;
  }
  // The guest throttles if_c with a token-bucket qdisc holding about a dozen frames: once it
  // is full the kernel answers ENOBUFS, which must come back as kEmpty, counted in tx_full.
  std::uint64_t oks = 0, empties = 0;
  for (int i = 0; i < 2000 && empties < 100; ++i) {
    const IoResult r = tx.try_send(make_frame(0x400, 64, tcss::hal::kFlagFd, 0));
    if (r == IoResult::kOk) ++oks;
    if (r == IoResult::kEmpty) ++empties;
    if (!c.expect(r != IoResult::kError, "try_send error instead of kEmpty")) break;
  }
  c.expect(empties > 0, "the throttled queue never reported full");
  c.expect(tx.stats().tx_full == empties, "tx_full differs from kEmpty count");
  c.expect(tx.stats().tx_errors == 0, "queue full counted as tx_errors");
  // send_batch on a full queue: kEmpty, a partial count, the refusal counted.
  CanFrame batch[8];
  for (auto& f : batch)
    f = make_frame(0x401, 8, 0, 1);
  std::size_t sent = 99;
  const IoResult br = tx.send_batch(batch, 8, sent);
  c.expect(br == IoResult::kEmpty && sent < 8, "send_batch on a full queue not kEmpty");
  c.expect(tx.stats().tx_full > empties, "send_batch refusal not counted");
  char d[160];
  std::snprintf(d, sizeof(d), "%s: %llu frames queued, then ENOBUFS -> kEmpty %llu times", if_c,
                static_cast<unsigned long long>(oks), static_cast<unsigned long long>(empties));
  c.report(d);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc > 1 && (std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0)) {
    std::printf(
        "usage: socketcan_selftest [IF_A [IF_B [IF_C]]]\n\n"
        "Checks SocketCanBus against a kernel CAN stack (the vcan VM runs it): IF_A and IF_B are\n"
        "vcan interfaces (default vcan0, vcan1); IF_C, when given, must be throttled by a small\n"
        "qdisc so sends meet ENOBUFS. Prints one TCSS-RESULT line per check; exit 1 on a "
        "failure.\n");
    return 0;
  }
  const char* if_a = argc > 1 ? argv[1] : "vcan0";
  const char* if_b = argc > 2 ? argv[2] : "vcan1";
  const char* if_c = argc > 3 ? argv[3] : nullptr;
  {
    SocketCanBus probe;
    if (probe.open(if_a, CanBusOptions{}) != SocketCanError::kOk) {
      result("open", "FAIL", "%s", probe.error_message());
      return 1;
    }
    result("open", "PASS", "%s opened with CAN FD, non-blocking, fd %d", if_a, probe.poll_fd());
  }
  test_open_errors(if_a);
  test_not_fd_capable();
  test_classical_and_fd(if_a);
  test_own_echo(if_a);
  test_filters(if_a);
  test_timestamps(if_a);
  test_error_frames(if_a);
  test_classical_only_socket(if_a);
  test_batch(if_a);
  measure_batch_cost(if_a);
  test_overflow_and_full(if_b);
  test_tx_queue_full(if_c);
  std::printf("TCSS-INFO socketcan_selftest finished with %d failure(s)\n", g_failures);
  return g_failures == 0 ? 0 : 1;
}

// SocketCanBus on the host: where the kernel has no CAN (these machines), open() must fail
// cleanly with EAFNOSUPPORT and a sentence; the bus then refuses I/O without crashing. The
// behaviour on a real kernel is tested inside the VM (tests/vm/socketcan_selftest.cpp).
#include "hal/socketcan_bus.hpp"

#include <errno.h>
#include <gtest/gtest.h>
#include <linux/can.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstring>
#include <string>

namespace tcss::hal {
namespace {

bool kernel_has_can() {
  const int fd = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (fd < 0) return false;
  ::close(fd);
  return true;
}

TEST(SocketCanBus, OpenFailsCleanlyWithEafnosupportWhereTheKernelHasNoCan) {
  if (kernel_has_can()) GTEST_SKIP() << "this kernel has CAN; the VM test covers it";
  // GIVEN a kernel without PF_CAN
  SocketCanBus bus;
  // WHEN opening vcan0
  const SocketCanError e = bus.open("vcan0", CanBusOptions{});
  // THEN the socket step fails with EAFNOSUPPORT and an actionable sentence
  EXPECT_EQ(e, SocketCanError::kSocket);
  EXPECT_EQ(bus.last_errno(), EAFNOSUPPORT);
  EXPECT_FALSE(bus.is_open());
  EXPECT_EQ(bus.poll_fd(), -1);
  const std::string msg = bus.error_message();
  EXPECT_NE(msg.find("vcan0"), std::string::npos) << msg;
  EXPECT_NE(msg.find("EAFNOSUPPORT"), std::string::npos) << msg;
  EXPECT_NE(msg.find("sim transport"), std::string::npos) << msg;
  EXPECT_STREQ(to_string(e), "socket");
}

TEST(SocketCanBus, BadNamesAreRejectedBeforeAnySyscall) {
  SocketCanBus bus;
  EXPECT_EQ(bus.open("", CanBusOptions{}), SocketCanError::kBadName);
  EXPECT_EQ(bus.last_errno(), 0);
  EXPECT_NE(std::strlen(bus.error_message()), 0u);
  EXPECT_EQ(bus.open(nullptr, CanBusOptions{}), SocketCanError::kBadName);
  EXPECT_EQ(bus.open("sixteen_chars_xx", CanBusOptions{}), SocketCanError::kBadName);
}

TEST(SocketCanBus, TooManyFiltersAreRejected) {
  SocketCanBus bus;
  CanBusOptions opt{};
  opt.filter_count = kMaxFilters + 1;
  EXPECT_EQ(bus.open("vcan0", opt), SocketCanError::kBadOptions);
  EXPECT_FALSE(bus.is_open());
}

TEST(SocketCanBus, IoOnAClosedBusIsAnErrorNotACrash) {
  // GIVEN a bus that never opened
  SocketCanBus bus;
  CanFrame f;
  f.id = 0x123;
  f.len = 2;
  // WHEN sending and receiving THEN kError with EBADF, counted
  EXPECT_EQ(bus.try_send(f), IoResult::kError);
  EXPECT_EQ(bus.last_errno(), EBADF);
  EXPECT_EQ(bus.try_receive(f), IoResult::kError);
  std::size_t n = 7;
  CanFrame batch[4];
  EXPECT_EQ(bus.receive_batch(batch, 4, n), IoResult::kError);
  EXPECT_EQ(n, 0u);
  EXPECT_EQ(bus.send_batch(batch, 4, n), IoResult::kError);
  EXPECT_EQ(n, 0u);
  EXPECT_EQ(bus.stats().tx_errors, 2u);
  EXPECT_EQ(bus.stats().rx_errors, 2u);
  EXPECT_EQ(bus.stats().tx_frames, 0u);
  bus.close();  // idempotent
  EXPECT_FALSE(bus.is_open());
}

}  // namespace
}  // namespace tcss::hal

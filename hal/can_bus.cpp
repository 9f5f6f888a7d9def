#include "hal/can_bus.hpp"

#include <poll.h>

#include <ctime>

namespace tcss::hal {

bool CanBus::wait_for_frame(std::int64_t timeout_ns) noexcept {
  const int fd = poll_fd();
  if (fd < 0) {
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    std::int64_t t = static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec + timeout_ns;
    ts.tv_sec = static_cast<time_t>(t / 1'000'000'000);
    ts.tv_nsec = static_cast<long>(t % 1'000'000'000);
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
    return true;
  }
  pollfd p{fd, POLLIN, 0};
  const int ms = static_cast<int>((timeout_ns + 999'999) / 1'000'000);
  return ::poll(&p, 1, ms) > 0;
}

}  // namespace tcss::hal

// tcss-sim-axes: the emulated axes computer on the axes bus.
#include <cstdio>
#include <vector>

#include "drivers/axes/axes_link.hpp"
#include "hal/clock.hpp"
#include "hal/periodic_timer.hpp"
#include "sim/emulated_axes_computer.hpp"
#include "sim/peer_cli.hpp"

int main(int argc, char** argv) {
  using namespace tcss;
  const sim::PeerOptions o = sim::parse_peer_options(
      argc, argv, "tcss-sim-axes",
      "Emulated axes computer: follows the set points tcss sends on the axes bus and reports\n"
      "measured joint positions, velocities and limit flags every 4 ms.",
      "vcan2");
  std::string err;
  hal::CanBusOptions bo;
  bo.filter_count = 1;
  bo.filters[0] = {drivers::axes::kSetpointFilterId, drivers::axes::kFilterMask, false, true};
  auto bus = hal::open_can_bus(o.transport, o.iface, bo, err);
  if (!bus) {
    std::fprintf(stderr, "tcss-sim-axes: %s\n", err.c_str());
    return 1;
  }
  sim::install_stop_handlers();
  sim::EmulatedAxesComputer ax(sim::default_axes_limits());
  sim::setup_peer_rt(o, "tcss-sim-axes");
  std::vector<sim::RecordedSetpoint> record;
  if (!o.record_path.empty())
    record.reserve(static_cast<std::size_t>(o.duration_s / 0.004 * 4) + 64);
  hal::MonotonicClock clock;
  hal::PeriodicTimer timer(clock, 4'000'000, 1'000'000, 3);
  timer.start(clock.now_ns() + static_cast<std::int64_t>(o.start_delay_s * 1e9));
  const auto cycles = static_cast<std::uint64_t>(o.duration_s / 0.004);
  std::uint64_t valid = 0;
  while (!sim::g_peer_stop.load()) {
    const hal::TickInfo t = timer.wait_next();
    if (o.duration_s != 0 && t.index >= cycles) break;
    hal::CanFrame f;
    while (bus->try_receive(f) == hal::IoResult::kOk) {
      if (!ax.on_frame(f)) continue;
      ++valid;
      const int arm = f.id == drivers::axes::kSetpointLeftId ? 0 : 1;
      const auto& rx = ax.setpoints();
      // The frame's own sample (the per-tick queue stops growing after a long stall).
      if (!o.record_path.empty() && rx.has_latest(arm)) record.push_back({arm, rx.latest(arm)});
    }
    ax.step(static_cast<std::uint32_t>(t.index), t.t_wake_ns, *bus);
  }
  if (!o.record_path.empty() &&
      !sim::write_setpoint_csv(o.record_path, record.data(), record.size())) {
    std::fprintf(stderr, "tcss-sim-axes: cannot write %s\n", o.record_path.c_str());
    return 1;
  }
  const auto& c = ax.setpoints().counters();
  std::printf(
      "tcss-sim-axes: %llu set points received (crc %llu, counter %llu), %llu feedback frames "
      "sent, %llu limit violations\n",
      static_cast<unsigned long long>(valid), static_cast<unsigned long long>(c.crc_errors),
      static_cast<unsigned long long>(c.counter_errors),
      static_cast<unsigned long long>(ax.feedback_sent()),
      static_cast<unsigned long long>(ax.limit_violations()));
  return 0;
}

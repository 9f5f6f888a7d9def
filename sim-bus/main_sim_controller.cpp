// tcss-sim-controller: the emulated main computer on the controller bus.
#include <cstdio>
#include <vector>

#include "hal/clock.hpp"
#include "hal/periodic_timer.hpp"
#include "sim/emulated_main_computer.hpp"
#include "sim/peer_cli.hpp"

int main(int argc, char** argv) {
  using namespace tcss;
  const sim::PeerOptions o = sim::parse_peer_options(
      argc, argv, "tcss-sim-controller",
      "Emulated main computer: streams a smooth joint trajectory for both arms (q_ref_ic,\n"
      "qdot_ref_ic) every 4 ms on the controller bus.",
      "vcan1");
  std::string err;
  hal::CanBusOptions bo;
  bo.rx_enabled = false;
  auto bus = hal::open_can_bus(o.transport, o.iface, bo, err);
  if (!bus) {
    std::fprintf(stderr, "tcss-sim-controller: %s\n", err.c_str());
    return 1;
  }
  sim::install_stop_handlers();
  sim::EmulatedMainComputer mc(sim::default_trajectory());
  sim::setup_peer_rt(o, "tcss-sim-controller");
  std::vector<sim::RecordedSetpoint> record;
  const auto cycles = static_cast<std::uint32_t>(o.duration_s / 0.004);
  if (!o.record_path.empty()) record.reserve(2 * (cycles + 1));
  hal::MonotonicClock clock;
  hal::PeriodicTimer timer(clock, 4'000'000, 1'000'000, 3);
  timer.start(clock.now_ns() + static_cast<std::int64_t>(o.start_delay_s * 1e9));
  std::uint32_t seq = 0;
  while (!sim::g_peer_stop.load() && (o.duration_s == 0 || seq < cycles)) {
    const hal::TickInfo t = timer.wait_next();
    // Logical ticks: a late wake-up catches up tick by tick, so every set point of the
    // trajectory is sent (in a burst after a stall), none skipped.
    while (seq <= t.index && (o.duration_s == 0 || seq < cycles)) {
      const auto sent_before = mc.sent();
      mc.step(seq, static_cast<double>(seq) * 0.004, *bus);
      if (!o.record_path.empty() && mc.sent() - sent_before == 2) {
        record.push_back({0, mc.last_sent(0)});
        record.push_back({1, mc.last_sent(1)});
      }
      ++seq;
    }
  }
  if (!o.record_path.empty() &&
      !sim::write_setpoint_csv(o.record_path, record.data(), record.size())) {
    std::fprintf(stderr, "tcss-sim-controller: cannot write %s\n", o.record_path.c_str());
    return 1;
  }
  std::printf(
      "tcss-sim-controller: %llu set-point frames sent, %llu failures, %llu late wake-ups\n",
      static_cast<unsigned long long>(mc.sent()),
      static_cast<unsigned long long>(mc.send_failures()),
      static_cast<unsigned long long>(timer.stats().late_wakeups));
  return mc.send_failures() == 0 ? 0 : 3;
}

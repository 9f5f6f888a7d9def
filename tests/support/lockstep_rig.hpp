// A single-process rig: the firmware's ControlCycle, the emulated main computer and the
// emulated axes computer on in-memory buses and a fake clock, stepped tick by tick. Used by
// tests that need the whole walking skeleton without threads or sockets.
#pragma once

#include <array>
#include <cstdint>

#include "drivers/axes/axes_link.hpp"
#include "drivers/controller/controller_link.hpp"
#include "firmware/control_cycle.hpp"
#include "hal/clock.hpp"
#include "hal/memory_can_bus.hpp"
#include "hal/periodic_timer.hpp"
#include "sim/emulated_axes_computer.hpp"
#include "sim/emulated_main_computer.hpp"

namespace tcss::test {

struct LockstepRig {
  static constexpr std::int64_t kPeriodNs = 4'000'000;

  hal::FakeClock clock{1'000'000'000};
  hal::MemoryCanHub sensor_hub{"sensor", clock};
  hal::MemoryCanHub controller_hub{"controller", clock};
  hal::MemoryCanHub axes_hub{"axes", clock};
  hal::MemoryCanBus* fw_sensor = sensor_hub.attach();
  hal::MemoryCanBus* fw_controller = controller_hub.attach();
  hal::MemoryCanBus* fw_axes = axes_hub.attach();
  hal::MemoryCanBus* mc_bus = controller_hub.attach();
  hal::MemoryCanBus* ax_bus = axes_hub.attach();
  std::array<firmware::RxRing, 3> rings{};
  firmware::TelemetryRing telemetry;
  firmware::ControlCycle cycle{
      firmware::CycleConfig{}, {&rings[0], &rings[1], &rings[2]}, *fw_axes, telemetry, nullptr};
  sim::EmulatedMainComputer main_computer{sim::default_trajectory()};
  sim::EmulatedAxesComputer axes_computer{sim::default_axes_limits()};
  hal::PeriodicTimer timer{clock, kPeriodNs, 500'000, 3};
  std::uint32_t seq = 0;
  bool controller_silent = false;
  bool axes_silent = false;

  LockstepRig() { timer.start(clock.now_ns() + kPeriodNs); }

  /// The rx phase of the real-time runner, done inline: bus → ring.
  void pump(hal::MemoryCanBus& bus, firmware::RxRing& ring) {
    hal::CanFrame f;
    while (bus.try_receive(f) == hal::IoResult::kOk) {
      if (!ring.try_push(f)) cycle.count_rx_drop_from_rx(0, 1);
    }
  }

  /// One 4 ms period: the main computer sends 1 ms before the firmware's tick, the firmware
  /// ticks, the axes computer consumes and reports feedback 1 ms after.
  firmware::CycleRecord step() {
    const std::int64_t due = timer.due_ns(timer.stats().ticks);
    clock.set_ns(due - 1'000'000);
    if (!controller_silent) main_computer.step(seq, seq * 0.004, *mc_bus);
    pump(*fw_sensor, rings[0]);
    pump(*fw_controller, rings[1]);
    pump(*fw_axes, rings[2]);
    const hal::TickInfo tick = timer.wait_next();
    cycle.run_tick(tick, clock);
    clock.set_ns(tick.t_due_ns + 1'000'000);
    hal::CanFrame f;
    while (ax_bus->try_receive(f) == hal::IoResult::kOk)
      axes_computer.on_frame(f);
    if (!axes_silent) axes_computer.step(seq, clock.now_ns(), *ax_bus);
    ++seq;
    firmware::CycleRecord r;
    while (telemetry.try_pop(r)) {
    }
    return cycle.last_record();
  }
};

}  // namespace tcss::test

// ControlCycle: the firmware's 4 ms tick, in a fixed phase order (docs/architecture.md):
//
//   1. inputs    drain each bus's rx ring of the frames stamped up to the tick's due time
//                (inputs are assigned to ticks by timestamp, not by arrival) and hand them to
//                the drivers (decode, E2E check)
//   2. links     advance the link state machines to the tick's logical time
//   2b. sense    (when attach_sensing() was called) sensor-board readings and camera skeletons
//                → the tick's ObstacleSet at the measured arm pose (firmware/sensor_path.hpp)
//   3. supervise safety supervisor: reactions and latched faults
//   4. setpoints the set-point law; for now the pass-through of eqs. (5.6)–(5.7):
//                q_ref = q_ref_ic, qdot_ref = qdot_ref_ic, every controller set point forwarded
//                unmodified and in order; or the supervisor's hold
//   5. outputs   encode and send to the axes bus
//   6. telemetry publish the tick's CycleRecord
//
// The step depends only on its state, the tick's logical time and the frames assigned to it,
// so the same cycle runs under the real-time runner, in lockstep, and in tests on a fake clock.
// Everything is allocated at construction. All member functions called per tick are @rt_safe.
#pragma once

#include <array>
#include <cstdint>
#include <memory>

#include "drivers/axes/axes_link.hpp"
#include "drivers/controller/controller_link.hpp"
#include "firmware/control_stage.hpp"
#include "firmware/frame_tap.hpp"
#include "firmware/hold_brake.hpp"
#include "firmware/sensor_path.hpp"
#include "firmware/supervisor.hpp"
#include "firmware/telemetry.hpp"
#include "hal/can_bus.hpp"
#include "hal/periodic_timer.hpp"
#include "hal/spsc_ring.hpp"

namespace tcss::firmware {

/// Ring between one bus's rx task (producer) and the control task (consumer).
using RxRing = hal::SpscRing<hal::CanFrame, 512>;

struct CycleConfig {
  std::int64_t period_ns = 4'000'000;
  drivers::StreamTimeouts controller_timeouts{};
  drivers::StreamTimeouts axes_timeouts{};
  /// Per-phase timing: also measure the thread CPU time of each phase (a system call per
  /// phase, so off by default; wall time per phase is always recorded).
  bool phase_cpu_time = false;
};

/// What a lockstep replay computes for a tick ahead of it, on its reading thread, from the
/// same frames (docs/replay.md): the sensing phase's outcome as the rest of the tick reads it,
/// and the kinematics at the controller's newest set points. The cycle then takes these
/// instead of running its own sensing phase, and the sensor bus's frames go to that sensing
/// phase instead of the cycle's ring; the reference kinematics are used only where they match
/// the tick's references bit for bit (control::ReferenceKinematics).
struct TickAhead {
  bool sensed = false;  ///< the sensing phase of this tick ran ahead
  ObstacleSet obstacles{};
  std::array<drivers::LinkState, 2> arm_state{};
  SensingRecord record{};  ///< as SensorPath::fill_record() (force_max_danger not set)
  /// The sensor bus's cumulative rx, unknown_id, crc_errors, counter_errors, invalid and the
  /// frames its ring dropped.
  BusCounters sensor_bus{};
  std::array<control::ReferenceKinematics, 2> reference{};
};

class ControlCycle {
 public:
  /// Frames drained per bus per tick: bounded work even under a flood (the rest waits).
  static constexpr int kMaxFramesPerTick = 256;
  /// @rt_safe The inputs phase on one ring: hands `take` the frames stamped up to t_due_ns,
  /// oldest first, at most kMaxFramesPerTick (a frame stamped later belongs to a later tick).
  template <class Take>
  static void drain_ring(RxRing& ring, std::int64_t t_due_ns, Take&& take) noexcept {
    for (int n = 0; n < kMaxFramesPerTick; ++n) {
      const hal::CanFrame* f = ring.front();
      if (f == nullptr || f->t_rx_ns > t_due_ns) break;
      take(*f);
      ring.pop();
    }
  }

  /// `rx` holds one ring per bus (sensor, controller, axes); `axes_bus` is where set points go.
  ControlCycle(const CycleConfig& cfg, std::array<RxRing*, kBuses> rx, hal::CanBus& axes_bus,
               TelemetryRing& telemetry, FrameTap* tap) noexcept;

  /// @rt_safe Runs one tick. `t_now` reads the clock (for the execution time only).
  void run_tick(const hal::TickInfo& tick, const hal::Clock& clock) noexcept;

  /// Counters kept by the rx tasks (ring drops, transport overflows) are added by them here.
  /// @rt_safe Called by the rx task of `bus` only.
  void count_rx_drop_from_rx(int bus, std::uint64_t n) noexcept;
  /// Frames of `bus` dropped before the cycle saw them (ring full, transport overflow), so far.
  [[nodiscard]] std::uint64_t rx_drops(int bus) const noexcept {
    return rx_drops_[static_cast<std::size_t>(bus)].load(std::memory_order_relaxed);
  }
  /// The part of rx_drops(bus) that the last tick's record counts.
  [[nodiscard]] std::uint64_t rx_drops_in_record(int bus) const noexcept {
    return rx_drops_seen_[static_cast<std::size_t>(bus)];
  }

  [[nodiscard]] const CycleRecord& last_record() const noexcept { return record_; }
  [[nodiscard]] const SafetySupervisor& supervisor() const noexcept { return supervisor_; }
  [[nodiscard]] const drivers::controller::ControllerLink& controller() const noexcept {
    return controller_;
  }
  [[nodiscard]] const drivers::axes::AxesLink& axes() const noexcept { return axes_; }
  [[nodiscard]] std::uint64_t telemetry_drops() const noexcept { return telemetry_.drops(); }

  // --- sensing (docs/architecture.md, "The 4 ms tick") -------------------------------------
  /// Init time, before the first tick: wires the sensor bus into the cycle. Without it the
  /// sensor bus's frames count as unknown and no board is supervised.
  void attach_sensing(const SensingConfig& cfg);
  /// The tick's obstacle set, for the control stage (empty when sensing is not attached).
  [[nodiscard]] const ObstacleSet& obstacles() const noexcept;
  /// @rt_safe What was computed ahead for the next run_tick() (null: nothing, the cycle runs
  /// every phase itself). Set before each tick; `a` must live until run_tick() returns. While
  /// ticks come with one, the cycle's own sensing phase does not run: between ticks,
  /// obstacles() and sensing() show that idle one.
  void set_ahead(const TickAhead* a) noexcept { ahead_ = a; }
  /// The sensing phase (nullptr when not attached); the non-const one is for the camera
  /// driver's push_skeleton_from_non_rt().
  [[nodiscard]] const SensorPath* sensing() const noexcept { return sensing_.get(); }
  [[nodiscard]] SensorPath* sensing() noexcept { return sensing_.get(); }
  /// The supervisor's output of the last tick (force_max_danger per arm among it).
  [[nodiscard]] const SupervisorOutput& supervision() const noexcept { return last_sv_; }

  // --- set-point law and controller protocol (docs/architecture.md, phase 4) ---------------
  /// Init time: danger field, constraint state machines, the chosen law and the protocol
  /// server. `controller_tx` carries the protocol answers (may be null: answers are counted as
  /// dropped). Without it the cycle only forwards set points (eqs. 5.6–5.7) and drops requests.
  void attach_control(const control::RobotModel& model, const ControlStageConfig& cfg,
                      hal::CanBus* controller_tx);
  [[nodiscard]] const ControlStage* control() const noexcept { return control_.get(); }
  /// Init time: a hold brakes within `model`'s joint limits (docs/safety.md) instead of
  /// stepping to zero velocity. attach_control() does this; without a control stage call it
  /// when a robot model is known.
  void set_hold_limits(const control::RobotModel& model) noexcept;

 private:
  void drain_inputs(std::int64_t t_due_ns) noexcept;
  void dispatch(int bus, const hal::CanFrame& f) noexcept;
  bool send(int arm, const drivers::JointSample& s) noexcept;
  void sense(std::int64_t t_due_ns, const hal::Clock& clock) noexcept;
  [[nodiscard]] drivers::LinkState sensor_arm_state(int arm) const noexcept;
  void send_answers() noexcept;

  CycleConfig cfg_;
  std::array<RxRing*, kBuses> rx_;
  hal::CanBus& axes_bus_;
  TelemetryRing& telemetry_;
  FrameTap* tap_;
  drivers::controller::ControllerLink controller_;
  drivers::axes::AxesLink axes_;
  SafetySupervisor supervisor_;
  HoldBrake brake_;  ///< the hold's braking stop; limits set by attach_control()
  std::array<drivers::JointSample, 2> last_sent_{};
  std::array<bool, 2> have_sent_{false, false};
  std::array<std::atomic<std::uint64_t>, kBuses> rx_drops_{};  // written by rx tasks
  std::array<std::uint64_t, kBuses> rx_drops_seen_{};          // as of the last record
  std::uint64_t tx_dropped_ = 0;
  bool tx_failed_this_tick_ = false;
  CycleRecord record_{};
  std::unique_ptr<SensorPath> sensing_;  ///< set at init by attach_sensing()
  SupervisorOutput last_sv_{};
  std::unique_ptr<ControlStage> control_;  ///< set at init by attach_control()
  hal::CanBus* controller_tx_ = nullptr;
  const TickAhead* ahead_ = nullptr;
};

}  // namespace tcss::firmware

// The lockstep rig (lockstep_rig.hpp) with the sensor path wired in: the firmware cycle gets
// the robot model and the default work cell, and simulated boards on the in-memory sensor bus
// cast their beams at the arms' measured pose (the emulated axes computer's feedback), the
// cell's fixtures and scripted people, 2 ms before each tick.
#pragma once

#include <memory>
#include <stdexcept>
#include <string>

#include "control/work_cell.hpp"
#include "firmware/sensor_path.hpp"
#include "lockstep_rig.hpp"
#include "sim/people.hpp"
#include "sim/simulated_boards.hpp"

namespace tcss::test {

/// The firmware's sensing configuration for yumi.toml in the default work cell, the robot
/// placed in the cell (`model` and `cell` get what was loaded). Throws when a file does not load.
inline firmware::SensingConfig default_sensing_config(control::RobotModel& model,
                                                      control::WorkCellConfig& cell) {
  const std::string src = TCSS_SOURCE_DIR;
  const auto rm = control::load_robot_model_file(src + "/config/robot/yumi.toml", model);
  if (!rm.ok()) throw std::runtime_error(rm.message());
  const auto rc = control::load_work_cell_file(src + "/config/cell/default.toml", cell);
  if (!rc.ok()) throw std::runtime_error(rc.message());
  control::apply_robot_base(cell.T_world_robot, model);
  firmware::SensingConfig sc;
  sc.enabled = true;
  sc.robot = model;
  sc.cell = cell.cell;
  sc.filter_tolerance_m = cell.filter_tolerance_m;
  return sc;
}

struct SensingRig {
  LockstepRig rig;
  control::RobotModel model;
  control::WorkCellConfig cell;
  hal::MemoryCanBus* boards_bus = rig.sensor_hub.attach();
  std::unique_ptr<sim::SimulatedBoards> boards;
  sim::WorldState world{};
  sim::PeopleScript people;
  std::int64_t t0_ns = 0;

  explicit SensingRig(const sim::SpotModelParams& params = {}, std::uint64_t seed = 7) {
    rig.cycle.attach_sensing(default_sensing_config(model, cell));
    boards = std::make_unique<sim::SimulatedBoards>(model, params, seed);
    sim::add_cell_fixtures(cell, world);
    t0_ns = rig.clock.now_ns();
  }

  [[nodiscard]] double t_s() const { return static_cast<double>(rig.clock.now_ns() - t0_ns) / 1e9; }

  firmware::CycleRecord step() {
    const std::int64_t due = rig.timer.due_ns(rig.timer.stats().ticks);
    rig.clock.set_ns(due - 2'000'000);
    std::array<control::JointVec, control::kArms> q{};
    const auto& fb = rig.cycle.axes().feedback();
    boards->set_measuring(fb.has_latest(0) && fb.has_latest(1));
    for (int a = 0; a < control::kArms; ++a) {
      q[static_cast<std::size_t>(a)].setZero();
      if (!fb.has_latest(a)) continue;
      for (int j = 0; j < control::kJoints; ++j)
        q[static_cast<std::size_t>(a)](j) = fb.latest(a).q_rad(j);
    }
    people.world_at(t_s(), world);
    (void)boards->step(rig.clock.now_ns(), q, world, *boards_bus);
    return rig.step();
  }
};

}  // namespace tcss::test

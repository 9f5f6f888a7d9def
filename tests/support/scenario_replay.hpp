// The replay options that replay a scenario run's frames.log with the firmware the scenario
// runner ran (docs/replay.md, "Replaying a scenario run"): the scenario's bus names, its robot
// placed in its cell, the sensing phase. The caller adds the control stage it wants.
#pragma once

#include <string>

#include "control/robot_model.hpp"
#include "control/work_cell.hpp"
#include "firmware/replay.hpp"
#include "scenario/scenario_file.hpp"

namespace tcss::test {

/// False with the loader's sentence in `error` when the robot or the cell does not load.
inline bool scenario_replay_options(const scenario::Scenario& s, firmware::ReplayOptions& o,
                                    std::string& error) {
  o.map = {{"sensor", 0}, {"controller", 1}, {"axes", 2}};
  control::ModelLoadResult r = control::load_robot_model_file(s.robot_path, o.sensing.robot);
  if (!r.ok()) {
    error = r.message();
    return false;
  }
  control::WorkCellConfig cell;
  r = control::load_work_cell_file(s.cell_path, cell);
  if (!r.ok()) {
    error = r.message();
    return false;
  }
  control::apply_robot_base(cell.T_world_robot, o.sensing.robot);
  o.sensing.cell = cell.cell;
  o.sensing.filter_tolerance_m = cell.filter_tolerance_m;
  o.sensing.enabled = true;
  return true;
}

}  // namespace tcss::test

// The shipped robot model (config/robot/yumi.toml), loaded once per test binary.
#pragma once

#include <stdexcept>
#include <string>

#include "control/robot_model.hpp"

namespace tcss::test {

/// Throws std::runtime_error with the loader's message when the file does not load.
inline const control::RobotModel& yumi_model() {
  static const control::RobotModel m = [] {
    control::RobotModel r;
    const auto res =
        control::load_robot_model_file(std::string(TCSS_SOURCE_DIR) + "/config/robot/yumi.toml", r);
    if (!res.ok()) throw std::runtime_error(res.message());
    return r;
  }();
  return m;
}

}  // namespace tcss::test

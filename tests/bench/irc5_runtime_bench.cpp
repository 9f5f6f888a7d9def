// Costs of the emulated IRC5: planning a move (inverse kinematics along a MoveL, MoveJ's
// arm-angle search) and a whole program run in virtual time (mean cost per 4 ms tick).
#include <benchmark/benchmark.h>

#include <string>
#include <vector>

#include "control/robot_model.hpp"
#include "sim/irc5_fake_server.hpp"
#include "sim/irc5_motion.hpp"
#include "sim/irc5_runtime.hpp"
#include "sim/task_program.hpp"

namespace {

using namespace tcss;

const control::RobotModel& yumi() {
  static const control::RobotModel m = [] {
    control::RobotModel r;
    (void)control::load_robot_model_file(std::string(TCSS_SOURCE_DIR) + "/config/robot/yumi.toml",
                                         r);
    return r;
  }();
  return m;
}

Eigen::Isometry3d down_at(double x, double y, double z) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(0, 0, 1, 0).toRotationMatrix();
  T.translation() = Eigen::Vector3d(x, y, z);
  return T;
}

// MoveJ to the estop program's first target: fourteen IK solutions from the start pose.
void BM_PlanMoveJ(benchmark::State& state) {
  sim::ArmMotion m;
  m.init(yumi().arms[1], sim::default_start_pose()[1]);
  control::JointVec q;
  for (auto _ : state) {
    benchmark::DoNotOptimize(m.solve_target(down_at(0.42, -0.26, 0.22), q));
  }
}
BENCHMARK(BM_PlanMoveJ)->Unit(benchmark::kMillisecond);

// A 100 mm vertical MoveL (101 samples of IK seeded from the previous one).
void BM_PlanMoveL100mm(benchmark::State& state) {
  sim::ArmMotion m;
  m.init(yumi().arms[1], sim::default_start_pose()[1]);
  control::JointVec q;
  (void)m.solve_target(down_at(0.42, -0.26, 0.22), q);
  m.init(yumi().arms[1], q);
  for (auto _ : state) {
    benchmark::DoNotOptimize(m.plan_linear(down_at(0.42, -0.26, 0.12), 100.0, false));
  }
}
BENCHMARK(BM_PlanMoveL100mm)->Unit(benchmark::kMillisecond);

// The dual-arm tray task from start to end; items = 4 ms ticks.
void BM_RunTrayTask(benchmark::State& state) {
  std::vector<sim::Program> progs;
  for (const char* n : {"tray_left.mod", "tray_right.mod"})
    progs.push_back(sim::load_task_program(std::string(TCSS_SOURCE_DIR) + "/tasks/" + n));
  std::int64_t ticks = 0;
  for (auto _ : state) {
    sim::CooperativeFakeServer srv;
    sim::Irc5Runtime rt(yumi(), progs, srv);
    while (rt.tick() == sim::RunState::kRunning) {
    }
    ticks += rt.tick_index();
  }
  state.SetItemsProcessed(ticks);
}
BENCHMARK(BM_RunTrayTask)->Unit(benchmark::kMillisecond);

}  // namespace
BENCHMARK_MAIN();

// Kinematics of both arms (FK, link segments and tip velocities, TCP, link-tip and swivel
// Jacobians, task Jacobian) plus the relative Jacobian of eq. (6.7), on the default model.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>

#include "control/kinematics.hpp"
#include "control/robot_model.hpp"

namespace {

using namespace tcss::control;

const RobotModel& model() {
  static const RobotModel m = [] {
    RobotModel out;
    const ModelLoadResult r =
        load_robot_model_file(std::string(TCSS_SOURCE_DIR) + "/" + kDefaultRobotModelPath, out);
    if (!r.ok()) {
      std::fprintf(stderr, "%s\n", r.message().c_str());
      std::exit(1);
    }
    return out;
  }();
  return m;
}

/// A few configurations within the limits, cycled so the branch predictor sees variety.
struct Inputs {
  static constexpr int kCount = 64;
  std::array<std::array<JointVec, kArms>, kCount> q{};
  std::array<std::array<JointVec, kArms>, kCount> qdot{};
  Inputs() {
    std::mt19937 rng(42u);
    for (int n = 0; n < kCount; ++n) {
      for (int a = 0; a < kArms; ++a) {
        for (int i = 0; i < kJoints; ++i) {
          const JointLimits& l = model().arms[a].joints[i].limits;
          std::uniform_real_distribution<double> u(l.q_min_rad, l.q_max_rad);
          std::uniform_real_distribution<double> v(-1.0, 1.0);
          q[n][a](i) = u(rng);
          qdot[n][a](i) = v(rng);
        }
      }
    }
  }
};

void BM_BothArmsKinematics(benchmark::State& state) {
  const Inputs in;
  std::array<ArmKinematics, kArms> out;
  int n = 0;
  for (auto _ : state) {
    const auto status = compute_robot_kinematics(model(), in.q[n], in.qdot[n], out);
    benchmark::DoNotOptimize(status);
    benchmark::DoNotOptimize(out);
    n = (n + 1) % Inputs::kCount;
  }
}
BENCHMARK(BM_BothArmsKinematics);

void BM_BothArmsKinematicsAndRelativeJacobian(benchmark::State& state) {
  const Inputs in;
  std::array<ArmKinematics, kArms> out;
  RelativeJacobian J_rel;
  int n = 0;
  for (auto _ : state) {
    const auto status = compute_robot_kinematics(model(), in.q[n], in.qdot[n], out);
    relative_jacobian(out[0], out[1], J_rel);
    benchmark::DoNotOptimize(status);
    benchmark::DoNotOptimize(out);
    benchmark::DoNotOptimize(J_rel);
    n = (n + 1) % Inputs::kCount;
  }
}
BENCHMARK(BM_BothArmsKinematicsAndRelativeJacobian);

}  // namespace

BENCHMARK_MAIN();

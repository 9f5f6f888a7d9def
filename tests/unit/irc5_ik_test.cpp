// Inverse kinematics of the emulated IRC5's planner (sim-bus/irc5_ik.hpp): seeded property
// tests on the YuMi model.
#include <gtest/gtest.h>

#include "yumi_model.hpp"

#include <cmath>
#include <random>
#include <string>

#include "control/kinematics.hpp"
#include "control/robot_model.hpp"
#include "sim/irc5_ik.hpp"

namespace {

using namespace tcss;
using control::JointVec;

const control::RobotModel& yumi() {
  return tcss::test::yumi_model();
}

JointVec random_q(const control::ArmModel& arm, std::mt19937& rng, double margin) {
  JointVec q;
  for (int j = 0; j < 7; ++j) {
    const auto& L = arm.joints[static_cast<std::size_t>(j)].limits;
    std::uniform_real_distribution<double> d(L.q_min_rad + margin, L.q_max_rad - margin);
    q(j) = d(rng);
  }
  return q;
}

TEST(Irc5Ik, RecoversPoseAndSwivelFromANearbySeed) {
  // GIVEN random reachable poses (forward kinematics of random joints) and seeds 0.1 rad away
  const unsigned seed = 20141;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> noise(-0.1, 0.1);
  int solved = 0;
  constexpr int kCases = 200;
  for (int c = 0; c < kCases; ++c) {
    const auto& arm = yumi().arms[static_cast<std::size_t>(c % 2)];
    const JointVec q_true = random_q(arm, rng, 0.3);
    sim::IkGoal goal;
    ASSERT_TRUE(sim::tcp_pose(arm, q_true, goal));
    JointVec seed_q = q_true;
    for (int j = 0; j < 7; ++j)
      seed_q(j) += noise(rng);
    // WHEN solving
    JointVec q;
    const sim::IkResult r = sim::solve_ik(arm, goal, seed_q, sim::IkOptions{}, q);
    if (r.status != sim::IkStatus::kOk) continue;
    ++solved;
    // THEN the solution reproduces the pose and the swivel, inside the joint limits
    sim::IkGoal got;
    ASSERT_TRUE(sim::tcp_pose(arm, q, got));
    EXPECT_LT((got.T_world_tcp.translation() - goal.T_world_tcp.translation()).norm(), 1e-6)
        << "seed " << seed << " case " << c;
    EXPECT_LT(
        control::orientation_error(goal.T_world_tcp.linear(), got.T_world_tcp.linear()).norm(),
        1e-5)
        << "seed " << seed << " case " << c;
    EXPECT_LT(std::abs(sim::wrap_angle(got.swivel_rad - goal.swivel_rad)), 1e-4)
        << "seed " << seed << " case " << c;
    for (int j = 0; j < 7; ++j) {
      const auto& L = arm.joints[static_cast<std::size_t>(j)].limits;
      EXPECT_GE(q(j), L.q_min_rad);
      EXPECT_LE(q(j), L.q_max_rad);
    }
  }
  // Nearly all converge from 0.1 rad.
  EXPECT_GE(solved, kCases * 95 / 100) << "seed " << seed;
}

TEST(Irc5Ik, FreeSwivelReachesThePoseAwayFromTheLimits) {
  const unsigned seed = 77;
  std::mt19937 rng(seed);
  int solved = 0;
  for (int c = 0; c < 50; ++c) {
    const auto& arm = yumi().arms[0];
    const JointVec q_true = random_q(arm, rng, 0.3);
    sim::IkGoal goal;
    ASSERT_TRUE(sim::tcp_pose(arm, q_true, goal));
    goal.swivel_rad = 1e3;  // ignored with a free swivel
    sim::IkOptions opt;
    opt.free_swivel = true;
    opt.max_iterations = 400;
    JointVec q;
    const sim::IkResult r = sim::solve_ik(arm, goal, q_true, opt, q);
    if (r.status != sim::IkStatus::kOk) continue;
    ++solved;
    sim::IkGoal got;
    ASSERT_TRUE(sim::tcp_pose(arm, q, got));
    EXPECT_LT((got.T_world_tcp.translation() - goal.T_world_tcp.translation()).norm(), 1e-6);
  }
  EXPECT_GE(solved, 45) << "seed " << seed;
}

TEST(Irc5Ik, UnreachableGoalIsReportedNotConverged) {
  const auto& arm = yumi().arms[0];
  sim::IkGoal goal;
  goal.T_world_tcp.translation() = Eigen::Vector3d(2.0, 0.0, 0.3);  // 2 m: out of reach
  JointVec q;
  const JointVec seed = JointVec::Zero();
  const sim::IkResult r = sim::solve_ik(arm, goal, seed, sim::IkOptions{}, q);
  EXPECT_EQ(r.status, sim::IkStatus::kNotConverged);
  EXPECT_GT(r.pos_err_m, 0.5);
  for (int j = 0; j < 7; ++j) {
    EXPECT_GE(q(j), arm.joints[static_cast<std::size_t>(j)].limits.q_min_rad);
    EXPECT_LE(q(j), arm.joints[static_cast<std::size_t>(j)].limits.q_max_rad);
  }
  goal.swivel_rad = std::nan("");
  EXPECT_EQ(sim::solve_ik(arm, goal, seed, sim::IkOptions{}, q).status, sim::IkStatus::kNonFinite);
}

TEST(Irc5Ik, WrapAngle) {
  EXPECT_NEAR(sim::wrap_angle(3.5), 3.5 - 2 * M_PI, 1e-12);
  EXPECT_NEAR(sim::wrap_angle(-3.5), -3.5 + 2 * M_PI, 1e-12);
  EXPECT_NEAR(sim::wrap_angle(M_PI), M_PI, 1e-12);
  EXPECT_NEAR(sim::wrap_angle(0.25), 0.25, 1e-12);
}

}  // namespace

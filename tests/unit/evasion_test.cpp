// Evasive torques (3.8)-(3.9) and the impedance filter (3.10).
#include "control/evasion.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "alloc_counter.hpp"

namespace tcss::control {
namespace {

ArmKinematics synthetic_arm(std::mt19937_64& rng) {
  std::normal_distribution<double> N;
  ArmKinematics arm;
  Vec3 p(0, 0, 0.3);
  for (auto& link : arm.links) {
    link.r_start_m = p;
    p += Vec3(N(rng), N(rng), N(rng)) * 0.1;
    link.r_end_m = p;
    link.J_start = PointJacobian::Random() * 0.3;
    link.J_end = PointJacobian::Random() * 0.3;
    const JointVec qd = JointVec::Random() * 0.2;
    link.v_start_mps = link.J_start * qd;
    link.v_end_mps = link.J_end * qd;
  }
  return arm;
}

TEST(Evasion, TorqueIsJacobianTransposeOfForceAtBothTips) {
  std::mt19937_64 rng(3);
  ArmKinematics arm = synthetic_arm(rng);
  ArmDanger danger;
  // GIVEN forces on links 2 and 5 only
  danger.links[2].force = Vec3(1, 2, 3);
  danger.links[5].force = Vec3(-1, 0, 0.5);
  // WHEN the evasive torques are computed
  const JointVec tau = evasive_torques(arm, danger);
  // THEN they are the sum of J^T F at both tips of those links, eq. (3.9)
  const JointVec expected = point_torque(arm.links[2].J_start, danger.links[2].force) +
                            point_torque(arm.links[2].J_end, danger.links[2].force) +
                            point_torque(arm.links[5].J_start, danger.links[5].force) +
                            point_torque(arm.links[5].J_end, danger.links[5].force);
  EXPECT_LT((tau - expected).norm(), 1e-12);
}

TEST(Evasion, ArmDangerTakesMaximumOverLinks) {
  std::mt19937_64 rng(5);
  const ArmKinematics arm = synthetic_arm(rng);
  const std::vector<Vec3> obstacles{arm.links[4].r_end_m + Vec3(0.05, 0, 0), Vec3(2, 2, 2)};
  ArmDanger d;
  evaluate_arm_danger(arm, obstacles, 0.5, d);
  ASSERT_GE(d.link_max, 0);
  for (const auto& l : d.links)
    EXPECT_LE(l.cdf_max, d.cdf_max);
  EXPECT_EQ(d.cdf_max, d.links[static_cast<std::size_t>(d.link_max)].cdf_max);
}

TEST(Evasion, NoObstaclesGiveNoTorque) {
  std::mt19937_64 rng(6);
  const ArmKinematics arm = synthetic_arm(rng);
  ArmDanger d;
  evaluate_arm_danger(arm, {}, 0.5, d);
  EXPECT_EQ(d.link_max, -1);
  EXPECT_EQ(evasive_torques(arm, d), JointVec::Zero());
}

TEST(ImpedanceFilter, StepResponseIsFirstOrderWithPoleDOverM) {
  ImpedanceFilter f;
  // GIVEN M = 2, D = 8 (pole 4 rad/s) on every joint
  ASSERT_TRUE(f.configure(JointVec::Constant(2.0), JointVec::Constant(8.0)));
  const JointVec tau = JointVec::Constant(4.0);
  // WHEN a constant torque is applied for 250 steps of 4 ms (1 s)
  for (int k = 0; k < 250; ++k)
    f.step(tau, 0.004);
  // THEN qdot follows tau/D (1 - e^{-t D/M}) exactly
  EXPECT_NEAR(f.qdot_ev()[0], 0.5 * (1.0 - std::exp(-4.0)), 1e-12);
  // AND settles at tau/D
  for (int k = 0; k < 5000; ++k)
    f.step(tau, 0.004);
  EXPECT_NEAR(f.qdot_ev()[3], 0.5, 1e-9);
}

TEST(ImpedanceFilter, StaticWhenMassIsZeroAndRejectsBadParameters) {
  ImpedanceFilter f;
  ASSERT_TRUE(f.configure(JointVec::Zero(), JointVec::Constant(5.0)));
  EXPECT_NEAR(f.step(JointVec::Constant(1.0), 0.004)[6], 0.2, 1e-15);
  EXPECT_FALSE(f.configure(JointVec::Constant(1.0), JointVec::Zero()));
  EXPECT_FALSE(f.configure(JointVec::Constant(-1.0), JointVec::Constant(1.0)));
  EXPECT_FALSE(f.configure(JointVec::Constant(NAN), JointVec::Constant(1.0)));
  // a bad dt keeps the state
  const JointVec before = f.qdot_ev();
  f.step(JointVec::Constant(9.0), -1.0);
  f.step(JointVec::Constant(9.0), NAN);
  EXPECT_EQ(f.qdot_ev(), before);
}

TEST(Evasion, NoHeapAllocation) {
  std::mt19937_64 rng(8);
  const ArmKinematics arm = synthetic_arm(rng);
  const std::vector<Vec3> obstacles(64, Vec3(0.2, 0.1, 0.4));
  ArmDanger d;
  ImpedanceFilter f;
  const std::size_t before = tcss::test::alloc_count();
  for (int k = 0; k < 10; ++k) {
    evaluate_arm_danger(arm, obstacles, 0.5, d);
    f.step(evasive_torques(arm, d), 0.004);
  }
  EXPECT_EQ(tcss::test::alloc_count(), before);
}

}  // namespace
}  // namespace tcss::control

// Null-space projection (5.1)-(5.5) and the closed-loop set-point laws (5.13)-(5.20).
#include "control/nullspace_law.hpp"

#include "control/evasion.hpp"
#include "control/return_trajectory.hpp"

#include <gtest/gtest.h>

#include <Eigen/SVD>
#include <random>

#include "alloc_counter.hpp"

namespace tcss::control {
namespace {

TaskJacobian random_jacobian(std::mt19937_64& rng) {
  std::normal_distribution<double> N;
  TaskJacobian J;
  for (int i = 0; i < 7; ++i) {
    for (int j = 0; j < 7; ++j)
      J(i, j) = N(rng);
  }
  return J;
}

CsVector random_cs(std::mt19937_64& rng) {
  std::bernoulli_distribution coin(0.6);
  CsVector cs;
  for (auto& c : cs)
    c = coin(rng) ? 1 : 0;
  return cs;
}

TEST(NullSpace, SelectionPicksEnforcedRowsInOrder) {
  ConstraintProjector p;
  TaskJacobian J;
  for (int i = 0; i < 7; ++i)
    J.row(i).setConstant(i);
  const CsVector cs{1, 0, 1, 0, 0, 1, 0};
  ConstraintProjector::Jac Jd = J;
  p.compute(Jd, cs.data(), DampingParams{});
  ASSERT_EQ(p.info().n_c, 3);  // eq. (5.1)
  EXPECT_EQ(p.ci()[0], 0);
  EXPECT_EQ(p.ci()[1], 2);
  EXPECT_EQ(p.ci()[2], 5);
  EXPECT_EQ(p.J_cs().row(1), J.row(2));  // eqs. (5.2)-(5.3)
}

TEST(NullSpace, SeededProjectorIsIdempotentAndAnnihilatesEnforcedRows) {
  const std::uint64_t seed = 1234;
  std::mt19937_64 rng(seed);
  ConstraintProjector p;
  for (int t = 0; t < 500; ++t) {
    TaskJacobian J = random_jacobian(rng);
    if (t % 5 == 1) J.row(2) = J.row(0) * 0.5;              // rank-deficient rows
    if (t % 5 == 2) J.col(3) = J.col(1);                    // dependent columns
    if (t % 5 == 3) J.row(4) = J.row(1) + 1e-4 * J.row(2);  // near-singular
    const CsVector cs = random_cs(rng);
    ConstraintProjector::Jac Jd = J;
    p.compute(Jd, cs.data(), DampingParams{});
    const auto& N = p.N_cs();
    ASSERT_LT((N * N - N).norm(), 1e-9) << "seed " << seed << " trial " << t;
    ASSERT_LT((N - N.transpose()).norm(), 1e-12) << "seed " << seed << " trial " << t;
    if (p.info().n_c > 0) {
      ASSERT_LT((p.J_cs() * N).norm(), 1e-8 * std::max(1.0, p.J_cs().norm()))
          << "seed " << seed << " trial " << t;
    }
    // the projected velocity leaves the enforced coordinates untouched, eq. (5.5)
    const JointVec qdot_ev = JointVec::Random();
    const JointVec proj = N * qdot_ev;
    if (p.info().n_c > 0) {
      ASSERT_LT((p.J_cs() * proj).norm(), 1e-8 * qdot_ev.norm() * J.norm());
    }
  }
}

TEST(NullSpace, UndampedPseudoInverseIsMoorePenrose) {
  std::mt19937_64 rng(9);
  ConstraintProjector p;
  for (int t = 0; t < 100; ++t) {
    const TaskJacobian J = random_jacobian(rng);
    const CsVector cs = random_cs(rng);
    ConstraintProjector::Jac Jd = J;
    p.compute(Jd, cs.data(), DampingParams{});
    if (p.info().n_c == 0 || p.info().lambda2 > 0.0) continue;
    const Eigen::MatrixXd Jcs = p.J_cs();
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(Jcs, Eigen::ComputeThinU | Eigen::ComputeThinV);
    const Eigen::MatrixXd ref = svd.solve(Eigen::MatrixXd::Identity(Jcs.rows(), Jcs.rows()));
    EXPECT_LT((Eigen::MatrixXd(p.J_cs_pinv()) - ref).norm(), 1e-9 * std::max(1.0, ref.norm()));
    // eq. (5.4) against the SVD form
    const Eigen::MatrixXd N = Eigen::MatrixXd::Identity(7, 7) - ref * Jcs;
    EXPECT_LT((Eigen::MatrixXd(p.N_cs()) - N).norm(), 1e-9);
  }
}

TEST(NullSpace, DampingFollowsTheRuleNearASingularity) {
  // GIVEN two enforced rows that are almost parallel (σ_min ~ 1e-6)
  TaskJacobian J = TaskJacobian::Zero();
  J(0, 0) = 1.0;
  J(1, 0) = 1.0;
  J(1, 1) = 1e-6;
  const CsVector cs{1, 1, 0, 0, 0, 0, 0};
  DampingParams d;
  d.epsilon = 0.05;
  d.lambda_max = 0.1;
  ConstraintProjector p;
  ConstraintProjector::Jac Jd = J;
  p.compute(Jd, cs.data(), d);
  const double s = p.info().sigma_min;
  EXPECT_LT(s, 1e-5);
  EXPECT_NEAR(p.info().lambda2, 0.01 * (1 - (s / 0.05) * (s / 0.05)), 1e-15);
  // THEN the damped pseudo-inverse stays bounded by 1/(2 λ)
  EXPECT_LT(p.J_cs_pinv().norm(), 1.0 / (2 * 0.1) + 1.0);
  // AND the projector stays exact
  EXPECT_LT((p.N_cs() * p.N_cs() - p.N_cs()).norm(), 1e-12);
  EXPECT_LT((p.J_cs() * p.N_cs()).norm(), 1e-9);
}

TEST(NullSpace, NothingEnforcedMeansIdentityProjector) {
  ConstraintProjector p;
  const CsVector cs{};
  ConstraintProjector::Jac Jd = TaskJacobian::Identity();
  p.compute(Jd, cs.data(), DampingParams{});
  EXPECT_EQ(p.info().n_c, 0);
  EXPECT_TRUE(Eigen::MatrixXd(p.N_cs()).isIdentity());
}

TEST(SetPointLaw, PassThroughWhenEverythingIsEnforcedWithoutReturns) {
  NullSpaceLaw law;
  SetPointInput in;
  in.q_ref_ic = JointVec::Constant(0.3);
  in.qdot_ref_ic = JointVec::Constant(0.1);
  in.qdot_ev = JointVec::Constant(5.0);
  SetPointOutput out;
  law.step(in, 0.004, out);
  EXPECT_EQ(out.law, SetPointLaw::kPassThrough);  // eqs. (5.6)-(5.7)
  EXPECT_EQ(out.q_ref, in.q_ref_ic);
  EXPECT_EQ(out.qdot_ref, in.qdot_ref_ic);
}

TEST(SetPointLaw, EvasionKeepsEnforcedCoordinatesOnTheControllerReference) {
  std::mt19937_64 rng(21);
  NullSpaceLaw law;
  ASSERT_TRUE(law.configure(TaskVec::Constant(20.0), DampingParams{}));
  SetPointInput in;
  in.J = random_jacobian(rng);
  in.cs = {1, 1, 1, 1, 1, 0, 0};
  in.qdot_ref_ic = JointVec::Random();
  in.qdot_ev = JointVec::Random() * 3;
  SetPointOutput out;
  law.step(in, 0.004, out);
  EXPECT_EQ(out.law, SetPointLaw::kEvasion);
  // THEN the enforced task velocities equal the controller's (5.10)-(5.13), zero error
  const TaskVec xdot = in.J * out.qdot_ref;
  const TaskVec xdot_ic = in.J * in.qdot_ref_ic;
  for (int i = 0; i < 5; ++i)
    EXPECT_NEAR(xdot[i], xdot_ic[i], 1e-9);
  // AND the evasive part acts only on the relaxed coordinates
  EXPECT_GT(out.qdot_ev_cs.norm(), 0.0);
  EXPECT_LT((in.J.topRows(5) * out.qdot_ev_cs).norm(), 1e-9);
  // AND q_ref integrates qdot_ref (5.14)
  EXPECT_LT((out.q_ref - (in.q_k + out.qdot_ref * 0.004)).norm(), 1e-15);
}

TEST(SetPointLaw, ClosedLoopConvergesAndReturnsFollowTheirTrajectory) {
  // GIVEN a linear robot x = J q with a drifted state, relaxed swivel and rz returning
  std::mt19937_64 rng(22);
  NullSpaceLaw law;
  ASSERT_TRUE(law.configure(TaskVec::Constant(25.0), DampingParams{}));
  const TaskJacobian J = random_jacobian(rng);
  JointVec q = JointVec::Random() * 0.1;
  SetPointInput in;
  in.J = J;
  in.cs = {1, 1, 1, 1, 1, 1, 0};
  in.rs = {false, false, false, false, false, true, false};
  in.q_ref_ic.setZero();
  in.x_ic.setZero();
  SetPointOutput out;
  const double dt = 0.004;
  for (int k = 0; k < 1000; ++k) {
    in.q_k = q;
    in.x_k = J * q;
    in.x_ret[5] = 0.2;  // return goal held at 0.2 for rz
    in.xdot_ret[5] = 0.0;
    law.step(in, dt, out);
    ASSERT_EQ(out.law, SetPointLaw::kReturn);
    q = out.q_ref;
  }
  const TaskVec x = J * q;
  // THEN the ic-rows reach the reference and the returning row its trajectory (5.19)-(5.20)
  for (int i = 0; i < 5; ++i)
    EXPECT_NEAR(x[i], 0.0, 1e-6);
  EXPECT_NEAR(x[5], 0.2, 1e-6);
}

TEST(SetPointLaw, InvalidInputHoldsTheArm) {
  NullSpaceLaw law;
  SetPointInput in;
  in.cs = {1, 1, 1, 0, 0, 0, 0};
  in.q_k = JointVec::Constant(0.2);
  in.qdot_ref_ic = JointVec::Constant(1.0);
  SetPointOutput out;
  law.step(in, 0.0, out);
  EXPECT_EQ(out.law, SetPointLaw::kHold);
  EXPECT_EQ(out.q_ref, in.q_k);
  EXPECT_EQ(out.qdot_ref, JointVec::Zero());
  in.J(2, 3) = NAN;
  law.step(in, 0.004, out);
  EXPECT_EQ(out.law, SetPointLaw::kHold);
  EXPECT_TRUE(out.q_ref.allFinite());
}

TEST(SetPointLaw, WrapAngle) {
  EXPECT_NEAR(wrap_angle(3 * std::numbers::pi / 2), -std::numbers::pi / 2, 1e-12);
  EXPECT_NEAR(wrap_angle(-3 * std::numbers::pi / 2), std::numbers::pi / 2, 1e-12);
  EXPECT_NEAR(wrap_angle(0.1), 0.1, 1e-15);
  EXPECT_NEAR(wrap_angle(std::numbers::pi), std::numbers::pi, 1e-12);
}

TEST(SetPointLaw, NoHeapAllocation) {
  std::mt19937_64 rng(23);
  NullSpaceLaw law;
  SetPointInput in;
  in.J = random_jacobian(rng);
  SetPointOutput out;
  const std::size_t before = tcss::test::alloc_count();
  for (int k = 0; k < 200; ++k) {
    in.cs = random_cs(rng);
    in.rs[static_cast<std::size_t>(k % 7)] = (k % 3) == 0;
    law.step(in, 0.004, out);
  }
  EXPECT_EQ(tcss::test::alloc_count(), before);
}

TEST(ControlStep, FullPipelineWithRisingAndFallingDangerMakesNoHeapAllocation) {
  // GIVEN one arm with synthetic kinematics, a person approaching and leaving, and all modules
  std::mt19937_64 rng(31);
  ArmKinematics arm;
  Vec3 p(0, 0, 0.4);
  for (auto& link : arm.links) {
    link.r_start_m = p;
    p += Vec3(0.15, 0.0, 0.02);
    link.r_end_m = p;
    link.J_start = PointJacobian::Random() * 0.3;
    link.J_end = PointJacobian::Random() * 0.3;
  }
  arm.J_task = random_jacobian(rng);
  std::array<Vec3, 64> obstacles{};
  ImpedanceFilter filter;
  ConstraintStateMachine csm;
  ASSERT_TRUE(csm.configure(CsmThresholds{2.0, 4.0, 6.0, 0.1}));
  SelectionVectors sel;
  ASSERT_EQ(parse_const_type("222111", sel).error, ConstTypeError::kOk);
  csm.activate(sel);
  std::array<ReturnTrajectory, kTaskDim> ret{};
  NullSpaceLaw law;
  ArmDanger danger;
  CsmOutput cso;
  SetPointInput in;
  SetPointOutput out;
  bool suspended = false;
  bool resumed = false;
  const std::size_t before = tcss::test::alloc_count();
  for (int k = 0; k < 3000; ++k) {
    // the person comes to 2 cm of link 3 and leaves again
    const double dist = 0.02 + std::abs(1500 - k) * 0.0005;
    for (std::size_t j = 0; j < obstacles.size(); ++j) {
      obstacles[j] = arm.links[3].r_end_m + Vec3(0.0, dist + 0.001 * static_cast<double>(j), 0.0);
    }
    evaluate_arm_danger(arm, obstacles, 0.5, danger);
    in.qdot_ev = filter.step(evasive_torques(arm, danger), 0.004);
    CsmInput ci;
    ci.cdf = danger.cdf_max;
    ci.skill_stopped = true;
    for (std::size_t i = 0; i < 7; ++i)
      ci.return_done[i] = !ret[i].active();
    csm.step(ci, cso);
    suspended = suspended || cso.state == CsmState::kSuspended;
    resumed = resumed || cso.resumed;
    for (std::size_t i = 0; i < 7; ++i) {
      if (cso.return_start[i]) ret[i].start(in.x_k[static_cast<int>(i)], 0.0);
      if (cso.return_cancel[i]) ret[i].cancel();
      const ReturnStep st = ret[i].step(0.0, 0.0, 0.004);
      in.x_ret[static_cast<int>(i)] = st.p;
      in.xdot_ret[static_cast<int>(i)] = st.v;
    }
    in.cs = cso.cs;
    in.rs = cso.rs;
    in.modify = cso.modify_set_points;
    in.J = arm.J_task;
    in.x_k = arm.J_task * in.q_k;
    law.step(in, 0.004, out);
    ASSERT_TRUE(out.q_ref.allFinite());
    in.q_k = out.q_ref;
  }
  // THEN the skill was suspended and resumed, and no heap operation happened
  EXPECT_EQ(tcss::test::alloc_count(), before);
  EXPECT_TRUE(suspended);
  EXPECT_TRUE(resumed);
  EXPECT_EQ(csm.state(), CsmState::kExecuting);
}

}  // namespace
}  // namespace tcss::control

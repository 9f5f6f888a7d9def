// Kinematics: every Jacobian row against central finite differences of the forward kinematics
// on seeded random configurations of both arms, the swivel angle's reference cases of section
// 2.3.4, Euler-angle conventions, and no heap use on the cycle path.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <string>

#include "alloc_counter.hpp"
#include "control/kinematics.hpp"
#include "control/robot_model.hpp"

namespace tcss::control {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kH = 1e-6;            // finite-difference step, rad
constexpr double kJacobianTol = 1e-7;  // central differences: O(h^2) + rounding / h
constexpr int kConfigsPerArm = 60;
constexpr std::uint32_t kBaseSeed = 20140314u;

double wrap(double a) {
  return std::remainder(a, 2.0 * kPi);
}

/// Rotation vector of R_a R_b^T (world frame), so that (rot(q+h) * rot(q-h)^T) / 2h -> omega.
Vec3 rotation_difference(const Mat3& R_a, const Mat3& R_b) {
  const Eigen::AngleAxisd aa(R_a * R_b.transpose());
  return aa.angle() * aa.axis();
}

class Kinematics : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string path = std::string(TCSS_SOURCE_DIR) + "/" + kDefaultRobotModelPath;
    const ModelLoadResult r = load_robot_model_file(path, model_);
    ASSERT_TRUE(r.ok()) << r.message();
  }

  /// Uniform within the joint limits, 0.05 rad inside them.
  JointVec random_q(const ArmModel& arm, std::mt19937& rng) const {
    JointVec q;
    for (int i = 0; i < kJoints; ++i) {
      const JointLimits& l = arm.joints[static_cast<std::size_t>(i)].limits;
      std::uniform_real_distribution<double> u(l.q_min_rad + 0.05, l.q_max_rad - 0.05);
      q(i) = u(rng);
    }
    return q;
  }

  ArmKinematics fk(const ArmModel& arm, const JointVec& q,
                   const JointVec& qdot = JointVec::Zero()) const {
    ArmKinematics k;
    const KinematicsStatus s = compute_arm_kinematics(arm, q, qdot, k);
    EXPECT_NE(s, KinematicsStatus::kNonFiniteInput);
    return k;
  }

  RobotModel model_;
};

TEST_F(Kinematics, GivenRandomConfigsWhenDifferencedThenTcpJacobianMatchesEveryRow) {
  for (int a = 0; a < kArms; ++a) {
    const ArmModel& arm = model_.arms[static_cast<std::size_t>(a)];
    for (int n = 0; n < kConfigsPerArm; ++n) {
      const std::uint32_t seed = kBaseSeed + static_cast<std::uint32_t>(1000 * a + n);
      SCOPED_TRACE("arm " + arm.name + " seed " + std::to_string(seed));
      std::mt19937 rng(seed);
      const JointVec q = random_q(arm, rng);
      const ArmKinematics k = fk(arm, q);
      for (int j = 0; j < kJoints; ++j) {
        JointVec qp = q;
        JointVec qm = q;
        qp(j) += kH;
        qm(j) -= kH;
        const ArmKinematics kp = fk(arm, qp);
        const ArmKinematics km = fk(arm, qm);
        const Vec3 v_fd = (kp.T_world_tcp.translation() - km.T_world_tcp.translation()) / (2 * kH);
        const Vec3 w_fd =
            rotation_difference(kp.T_world_tcp.linear(), km.T_world_tcp.linear()) / (2 * kH);
        for (int r = 0; r < 3; ++r) {
          EXPECT_NEAR(k.J_tcp(r, j), v_fd(r), kJacobianTol) << "linear row " << r << " col " << j;
          EXPECT_NEAR(k.J_tcp(3 + r, j), w_fd(r), kJacobianTol)
              << "angular row " << r << " col " << j;
        }
      }
      // J_task rows 0..5 are the geometric TCP Jacobian (eq. 5.24).
      EXPECT_TRUE(k.J_task.topRows<kTcpDim>().isApprox(k.J_tcp, 0.0));
      EXPECT_TRUE(k.x_task.head<3>().isApprox(k.T_world_tcp.translation(), 0.0));
    }
  }
}

TEST_F(Kinematics, GivenRandomConfigsWhenDifferencedThenLinkTipJacobiansAndVelocitiesMatch) {
  for (int a = 0; a < kArms; ++a) {
    const ArmModel& arm = model_.arms[static_cast<std::size_t>(a)];
    for (int n = 0; n < kConfigsPerArm; ++n) {
      const std::uint32_t seed = kBaseSeed + 50000u + static_cast<std::uint32_t>(1000 * a + n);
      SCOPED_TRACE("arm " + arm.name + " seed " + std::to_string(seed));
      std::mt19937 rng(seed);
      const JointVec q = random_q(arm, rng);
      std::uniform_real_distribution<double> u(-1.0, 1.0);
      JointVec qdot;
      for (int i = 0; i < kJoints; ++i)
        qdot(i) = u(rng);
      const ArmKinematics k = fk(arm, q, qdot);
      for (int j = 0; j < kJoints; ++j) {
        JointVec qp = q;
        JointVec qm = q;
        qp(j) += kH;
        qm(j) -= kH;
        const ArmKinematics kp = fk(arm, qp);
        const ArmKinematics km = fk(arm, qm);
        for (int i = 0; i < kLinks; ++i) {
          const auto& l = k.links[static_cast<std::size_t>(i)];
          const auto& lp = kp.links[static_cast<std::size_t>(i)];
          const auto& lm = km.links[static_cast<std::size_t>(i)];
          const Vec3 ds = (lp.r_start_m - lm.r_start_m) / (2 * kH);
          const Vec3 de = (lp.r_end_m - lm.r_end_m) / (2 * kH);
          for (int r = 0; r < 3; ++r) {
            EXPECT_NEAR(l.J_start(r, j), ds(r), kJacobianTol) << "link " << i << " start";
            EXPECT_NEAR(l.J_end(r, j), de(r), kJacobianTol) << "link " << i << " end";
          }
        }
      }
      // Tip velocities along qdot, by differencing along the qdot direction.
      const ArmKinematics kp = fk(arm, q + kH * qdot);
      const ArmKinematics km = fk(arm, q - kH * qdot);
      for (int i = 0; i < kLinks; ++i) {
        const auto& l = k.links[static_cast<std::size_t>(i)];
        const Vec3 vs = (kp.links[static_cast<std::size_t>(i)].r_start_m -
                         km.links[static_cast<std::size_t>(i)].r_start_m) /
                        (2 * kH);
        const Vec3 ve = (kp.links[static_cast<std::size_t>(i)].r_end_m -
                         km.links[static_cast<std::size_t>(i)].r_end_m) /
                        (2 * kH);
        EXPECT_LT((l.v_start_mps - vs).norm(), 1e-7) << "link " << i;
        EXPECT_LT((l.v_end_mps - ve).norm(), 1e-7) << "link " << i;
        EXPECT_DOUBLE_EQ(l.radius_m, arm.link_radius_m[static_cast<std::size_t>(i)]);
      }
    }
  }
}

TEST_F(Kinematics, GivenPointFixedToALinkWhenDifferencedThenPointJacobianMatches) {
  for (int a = 0; a < kArms; ++a) {
    const ArmModel& arm = model_.arms[static_cast<std::size_t>(a)];
    for (int n = 0; n < 20; ++n) {
      const std::uint32_t seed = kBaseSeed + 210000u + static_cast<std::uint32_t>(1000 * a + n);
      SCOPED_TRACE("arm " + arm.name + " seed " + std::to_string(seed));
      std::mt19937 rng(seed);
      const JointVec q = random_q(arm, rng);
      std::uniform_real_distribution<double> u(-0.1, 0.1);
      const ArmKinematics k = fk(arm, q);
      std::array<Eigen::Isometry3d, kLinks> T;
      ASSERT_EQ(compute_link_frames(arm, q, T), KinematicsStatus::kOk);
      for (int i = 0; i < kLinks; ++i) {
        // Link frames sit on the link start tips.
        EXPECT_TRUE(T[static_cast<std::size_t>(i)].translation().isApprox(
            k.links[static_cast<std::size_t>(i)].r_start_m, 1e-12));
        const Vec3 p_link(u(rng), u(rng), u(rng));  // a point fixed in link i's frame
        PointJacobian J;
        point_jacobian(k, i, T[static_cast<std::size_t>(i)] * p_link, J);
        for (int j = 0; j < kJoints; ++j) {
          JointVec qp = q;
          JointVec qm = q;
          qp(j) += kH;
          qm(j) -= kH;
          std::array<Eigen::Isometry3d, kLinks> Tp;
          std::array<Eigen::Isometry3d, kLinks> Tm;
          ASSERT_EQ(compute_link_frames(arm, qp, Tp), KinematicsStatus::kOk);
          ASSERT_EQ(compute_link_frames(arm, qm, Tm), KinematicsStatus::kOk);
          const Vec3 d = (Tp[static_cast<std::size_t>(i)] * p_link -
                          Tm[static_cast<std::size_t>(i)] * p_link) /
                         (2 * kH);
          EXPECT_LT((J.col(j) - d).norm(), kJacobianTol) << "link " << i << " col " << j;
        }
        // On the segment the point Jacobian interpolates the tip Jacobians.
        const auto& l = k.links[static_cast<std::size_t>(i)];
        point_jacobian(k, i, 0.7 * l.r_start_m + 0.3 * l.r_end_m, J);
        EXPECT_TRUE(J.isApprox(0.7 * l.J_start + 0.3 * l.J_end, 1e-9) ||
                    (J - (0.7 * l.J_start + 0.3 * l.J_end)).norm() < 1e-12);
      }
    }
  }
}

TEST_F(Kinematics, GivenAnyConfigWhenComputedThenLinksFormAChainEndingAtTheTcp) {
  std::mt19937 rng(kBaseSeed + 7u);
  for (int a = 0; a < kArms; ++a) {
    const ArmModel& arm = model_.arms[static_cast<std::size_t>(a)];
    const ArmKinematics k = fk(arm, random_q(arm, rng));
    // Link 1 starts at joint 1's origin, which does not move with q.
    const Vec3 r_j1 = arm.T_world_base * arm.joints[0].T_parent_joint.translation();
    EXPECT_TRUE(k.links[0].r_start_m.isApprox(r_j1, 1e-12));
    for (int i = 0; i + 1 < kLinks; ++i) {
      EXPECT_EQ(k.links[static_cast<std::size_t>(i)].r_end_m,
                k.links[static_cast<std::size_t>(i + 1)].r_start_m);
    }
    EXPECT_EQ(k.links[kLinks - 1].r_end_m, Vec3(k.T_world_tcp.translation()));
    EXPECT_EQ(k.r_shoulder_m, k.links[1].r_start_m);
    EXPECT_EQ(k.r_elbow_m, k.links[3].r_start_m);
    EXPECT_EQ(k.r_wrist_m, k.links[5].r_start_m);
  }
}

TEST_F(Kinematics, GivenRandomConfigsWhenDifferencedThenSwivelRowMatches) {
  int checked = 0;
  for (int a = 0; a < kArms; ++a) {
    const ArmModel& arm = model_.arms[static_cast<std::size_t>(a)];
    for (int n = 0; n < kConfigsPerArm; ++n) {
      const std::uint32_t seed = kBaseSeed + 90000u + static_cast<std::uint32_t>(1000 * a + n);
      SCOPED_TRACE("arm " + arm.name + " seed " + std::to_string(seed));
      std::mt19937 rng(seed);
      const JointVec q = random_q(arm, rng);
      ArmKinematics k;
      const KinematicsStatus s = compute_arm_kinematics(arm, q, JointVec::Zero(), k);
      const SwivelAngle sw = swivel_angle(k.r_shoulder_m, k.r_elbow_m, k.r_wrist_m, Vec3::UnitZ());
      EXPECT_DOUBLE_EQ(sw.sw_rad, k.x_task(6));
      if (s != KinematicsStatus::kOk || sw.radius_m < 0.02) continue;  // too close to undefined
      ++checked;
      for (int j = 0; j < kJoints; ++j) {
        JointVec qp = q;
        JointVec qm = q;
        qp(j) += kH;
        qm(j) -= kH;
        const double d = wrap(fk(arm, qp).x_task(6) - fk(arm, qm).x_task(6)) / (2 * kH);
        EXPECT_NEAR(k.J_task(6, j), d, 1e-6) << "col " << j;
      }
    }
  }
  EXPECT_GT(checked, kConfigsPerArm);  // most random configurations are regular
}

TEST_F(Kinematics, GivenRandomConfigsWhenDifferencedThenAnalyticEulerJacobianMatches) {
  for (int a = 0; a < kArms; ++a) {
    const ArmModel& arm = model_.arms[static_cast<std::size_t>(a)];
    for (int n = 0; n < kConfigsPerArm; ++n) {
      const std::uint32_t seed = kBaseSeed + 130000u + static_cast<std::uint32_t>(1000 * a + n);
      SCOPED_TRACE("arm " + arm.name + " seed " + std::to_string(seed));
      std::mt19937 rng(seed);
      const JointVec q = random_q(arm, rng);
      const ArmKinematics k = fk(arm, q);
      if (std::cos(k.x_task(4)) < 0.05) continue;  // near gimbal lock
      TaskJacobian J_A;
      ASSERT_TRUE(analytic_task_jacobian(k, J_A));
      for (int j = 0; j < kJoints; ++j) {
        JointVec qp = q;
        JointVec qm = q;
        qp(j) += kH;
        qm(j) -= kH;
        const TaskVec xp = fk(arm, qp).x_task;
        const TaskVec xm = fk(arm, qm).x_task;
        for (int r = 3; r < 6; ++r) {
          EXPECT_NEAR(J_A(r, j), wrap(xp(r) - xm(r)) / (2 * kH), 1e-5) << "row " << r;
        }
      }
      EXPECT_TRUE(J_A.topRows<3>().isApprox(k.J_task.topRows<3>(), 0.0));
    }
  }
}

TEST_F(Kinematics, GivenRandomConfigsWhenDifferencedThenRelativeJacobianMatches) {
  for (int n = 0; n < kConfigsPerArm; ++n) {
    const std::uint32_t seed = kBaseSeed + 170000u + static_cast<std::uint32_t>(n);
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937 rng(seed);
    const ArmModel& L = model_.arm(Arm::kLeft);
    const ArmModel& R = model_.arm(Arm::kRight);
    const JointVec q_L = random_q(L, rng);
    const JointVec q_R = random_q(R, rng);
    const ArmKinematics k_L = fk(L, q_L);
    const ArmKinematics k_R = fk(R, q_R);
    RelativeJacobian J_rel;
    relative_jacobian(k_L, k_R, J_rel);
    for (int c = 0; c < 2 * kJoints; ++c) {
      JointVec qp_L = q_L, qm_L = q_L, qp_R = q_R, qm_R = q_R;
      if (c < kJoints) {
        qp_L(c) += kH;
        qm_L(c) -= kH;
      } else {
        qp_R(c - kJoints) += kH;
        qm_R(c - kJoints) -= kH;
      }
      const Eigen::Isometry3d Tp = relative_pose(fk(L, qp_L), fk(R, qp_R));
      const Eigen::Isometry3d Tm = relative_pose(fk(L, qm_L), fk(R, qm_R));
      const Vec3 v_fd = (Tp.translation() - Tm.translation()) / (2 * kH);
      const Vec3 w_fd = rotation_difference(Tp.linear(), Tm.linear()) / (2 * kH);
      for (int r = 0; r < 3; ++r) {
        EXPECT_NEAR(J_rel(r, c), v_fd(r), kJacobianTol) << "row " << r << " col " << c;
        EXPECT_NEAR(J_rel(3 + r, c), w_fd(r), kJacobianTol) << "row " << 3 + r << " col " << c;
      }
    }
  }
}

/// Joint velocities of a few rad/s, as the arms run.
JointVec random_qdot(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  JointVec qd;
  for (int i = 0; i < kJoints; ++i)
    qd(i) = u(rng);
  return qd;
}

TEST_F(Kinematics, GivenRandomStatesWhenDifferencedAlongQdotThenTaskJacobianRateMatches) {
  // J̇ = d/dt J_task(q + t q̇) at t = 0, by central differences in t (step kH / |q̇|-ish).
  int checked = 0;
  for (const Arm which : {Arm::kLeft, Arm::kRight}) {
    const ArmModel& arm = model_.arm(which);
    for (int n = 0; n < kConfigsPerArm; ++n) {
      const std::uint32_t seed =
          kBaseSeed + 180000u + static_cast<std::uint32_t>(n) + (which == Arm::kRight ? 1000u : 0u);
      SCOPED_TRACE("seed " + std::to_string(seed));
      std::mt19937 rng(seed);
      const JointVec q = random_q(arm, rng);
      const JointVec qd = random_qdot(rng);
      ArmKinematics k;
      ASSERT_EQ(compute_arm_kinematics(arm, q, qd, k), KinematicsStatus::kOk);
      TaskJacobian Jdot;
      task_jacobian_rate(arm, k, qd, Jdot);
      const TaskJacobian J_p = fk(arm, q + kH * qd).J_task;
      const TaskJacobian J_m = fk(arm, q - kH * qd).J_task;
      const TaskJacobian Jdot_fd = (J_p - J_m) / (2 * kH);
      for (int r = 0; r < kTaskDim; ++r) {
        for (int c = 0; c < kJoints; ++c) {
          // The swivel row's second derivatives are larger: a relative bound on it.
          const double tol = r == 6 ? 1e-6 * std::max(1.0, std::abs(Jdot_fd(r, c))) : 1e-6;
          EXPECT_NEAR(Jdot(r, c), Jdot_fd(r, c), tol) << "row " << r << " col " << c;
        }
      }
      ++checked;
    }
  }
  EXPECT_EQ(checked, 2 * kConfigsPerArm);
}

TEST_F(Kinematics, GivenRandomStatesWhenDifferencedAlongQdotThenRelativeRateMatches) {
  for (int n = 0; n < kConfigsPerArm; ++n) {
    const std::uint32_t seed = kBaseSeed + 190000u + static_cast<std::uint32_t>(n);
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937 rng(seed);
    const ArmModel& L = model_.arm(Arm::kLeft);
    const ArmModel& R = model_.arm(Arm::kRight);
    const JointVec q_L = random_q(L, rng);
    const JointVec q_R = random_q(R, rng);
    const JointVec qd_L = random_qdot(rng);
    const JointVec qd_R = random_qdot(rng);
    const ArmKinematics k_L = fk(L, q_L, qd_L);
    const ArmKinematics k_R = fk(R, q_R, qd_R);
    TaskJacobian Jd_L;
    TaskJacobian Jd_R;
    task_jacobian_rate(L, k_L, qd_L, Jd_L);
    task_jacobian_rate(R, k_R, qd_R, Jd_R);
    const Eigen::Matrix<double, kTcpDim, 1> rate =
        relative_jacobian_rate_qdot(k_L, k_R, qd_L, qd_R, Jd_L, Jd_R);
    Eigen::Matrix<double, 2 * kJoints, 1> qd;
    qd << qd_L, qd_R;
    RelativeJacobian J_p;
    RelativeJacobian J_m;
    relative_jacobian(fk(L, q_L + kH * qd_L), fk(R, q_R + kH * qd_R), J_p);
    relative_jacobian(fk(L, q_L - kH * qd_L), fk(R, q_R - kH * qd_R), J_m);
    const Eigen::Matrix<double, kTcpDim, 1> rate_fd = (J_p - J_m) * qd / (2 * kH);
    for (int r = 0; r < kTcpDim; ++r)
      EXPECT_NEAR(rate(r), rate_fd(r), 1e-5) << "row " << r;
    EXPECT_GT(rate.norm(), 1e-3);  // not trivially zero
  }
}

TEST_F(Kinematics, GivenBothArmsWhenComputedThenSameAsOneByOneAndNoHeapUsed) {
  std::mt19937 rng(kBaseSeed + 3u);
  const std::array<JointVec, kArms> q{random_q(model_.arms[0], rng), random_q(model_.arms[1], rng)};
  const std::array<JointVec, kArms> qdot{JointVec::Constant(0.3), JointVec::Constant(-0.2)};
  std::array<ArmKinematics, kArms> out;
  RelativeJacobian J_rel;
  TaskJacobian J_A;
  std::array<KinematicsStatus, kArms> status{};
  bool analytic_ok = false;
  bool frames_ok = true;
  {
    // WHEN the per-cycle functions run under the allocation counter
    const test::AllocCounter counter;
#ifdef EIGEN_RUNTIME_NO_MALLOC
    Eigen::internal::set_is_malloc_allowed(false);  // Eigen asserts if it allocates (debug)
#endif
    for (int rep = 0; rep < 100; ++rep) {
      status = compute_robot_kinematics(model_, q, qdot, out);
      relative_jacobian(out[0], out[1], J_rel);
      analytic_ok = analytic_task_jacobian(out[0], J_A);
      std::array<Eigen::Isometry3d, kLinks> T;
      frames_ok =
          frames_ok && compute_link_frames(model_.arms[1], q[1], T) == KinematicsStatus::kOk;
      PointJacobian J_p;
      point_jacobian(out[1], 3, T[3] * Vec3(0.01, 0.02, 0.03), J_p);
    }
#ifdef EIGEN_RUNTIME_NO_MALLOC
    Eigen::internal::set_is_malloc_allowed(true);
#endif
    // THEN nothing touched the heap
    EXPECT_EQ(counter.allocations(), 0);
    EXPECT_EQ(counter.frees(), 0);
  }
  EXPECT_TRUE(analytic_ok || std::cos(out[0].x_task(4)) < 1e-6);
  EXPECT_TRUE(frames_ok);
  for (int a = 0; a < kArms; ++a) {
    EXPECT_NE(status[static_cast<std::size_t>(a)], KinematicsStatus::kNonFiniteInput);
    const ArmKinematics one = fk(model_.arms[static_cast<std::size_t>(a)],
                                 q[static_cast<std::size_t>(a)], qdot[static_cast<std::size_t>(a)]);
    EXPECT_EQ(one.J_task, out[static_cast<std::size_t>(a)].J_task);
    EXPECT_EQ(one.x_task, out[static_cast<std::size_t>(a)].x_task);
  }
}

// The partial computations are the full one's values bit for bit (the replay of a recording
// compares outputs byte for byte), and the link frames from the same pass are
// compute_link_frames' own.
TEST_F(Kinematics, GivenPartsWhenComputedThenBitForBitTheFullValuesAndLinkFrames) {
  std::mt19937 rng(kBaseSeed + 11u);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int a = 0; a < kArms; ++a) {
    const ArmModel& arm = model_.arms[static_cast<std::size_t>(a)];
    for (int c = 0; c < kConfigsPerArm; ++c) {
      const JointVec q = random_q(arm, rng);
      JointVec qdot;
      for (int j = 0; j < kJoints; ++j)
        qdot(j) = u(rng);
      const ArmKinematics full = fk(arm, q, qdot);
      // GIVEN outputs filled with a marker the partial computations must not overwrite
      ArmKinematics task;
      ArmKinematics geo;
      for (ArmKinematics* k : {&task, &geo}) {
        for (LinkSegment& l : k->links) {
          l.J_start.setConstant(7.0);
          l.r_start_m.setConstant(7.0);
        }
        k->J_task.setConstant(7.0);
      }
      std::array<Eigen::Isometry3d, kLinks> T_pass;
      std::array<Eigen::Isometry3d, kLinks> T_ref;
      const KinematicsStatus st =
          compute_arm_kinematics(arm, q, qdot, task, KinematicsParts::kTask, &T_pass);
      const KinematicsStatus sg =
          compute_arm_kinematics(arm, q, qdot, geo, KinematicsParts::kGeometry);
      ASSERT_EQ(compute_link_frames(arm, q, T_ref), KinematicsStatus::kOk);
      EXPECT_EQ(st, compute_arm_kinematics(arm, q, qdot, geo, KinematicsParts::kAll));
      EXPECT_NE(sg, KinematicsStatus::kNonFiniteInput);
      // THEN the task quantities are the full ones, the links untouched (kTask)
      EXPECT_EQ(task.T_world_tcp.matrix(), full.T_world_tcp.matrix());
      EXPECT_EQ(task.x_task, full.x_task);
      EXPECT_EQ(task.J_task, full.J_task);
      EXPECT_EQ(task.J_tcp, full.J_tcp);
      EXPECT_EQ(task.links[0].r_start_m, Vec3::Constant(7.0));
      for (int i = 0; i < kLinks; ++i) {
        const auto ui = static_cast<std::size_t>(i);
        EXPECT_EQ(T_pass[ui].matrix(), T_ref[ui].matrix()) << "link " << i;
      }
    }
  }
  // AND kGeometry gives the segments and the TCP pose, and leaves the Jacobians alone
  ArmKinematics geo;
  geo.links[2].J_start.setConstant(7.0);
  geo.J_task.setConstant(7.0);
  std::mt19937 rng2(kBaseSeed + 12u);
  const JointVec q = random_q(model_.arms[0], rng2);
  const ArmKinematics full = fk(model_.arms[0], q, JointVec::Constant(0.4));
  (void)compute_arm_kinematics(model_.arms[0], q, JointVec::Constant(0.4), geo,
                               KinematicsParts::kGeometry);
  for (int i = 0; i < kLinks; ++i) {
    const auto ui = static_cast<std::size_t>(i);
    EXPECT_EQ(geo.links[ui].r_start_m, full.links[ui].r_start_m);
    EXPECT_EQ(geo.links[ui].r_end_m, full.links[ui].r_end_m);
    EXPECT_EQ(geo.links[ui].radius_m, full.links[ui].radius_m);
  }
  EXPECT_EQ(geo.T_world_tcp.matrix(), full.T_world_tcp.matrix());
  EXPECT_EQ(geo.links[2].J_start, PointJacobian::Constant(7.0));
  EXPECT_EQ(geo.J_task, TaskJacobian::Constant(7.0));
}

TEST(AllocCounter, GivenAHeapAllocationWhenCountedThenSeen) {
  // The counter itself must be able to fail the test above.
  const test::AllocCounter counter;
  auto* p = new double(1.0);
  delete p;
  EXPECT_GE(counter.allocations(), 1);
  EXPECT_GE(counter.frees(), 1);
}

TEST_F(Kinematics, GivenNonFiniteJointValuesWhenComputedThenRejectedAndOutputUntouched) {
  ArmKinematics k;
  k.x_task.setConstant(42.0);
  JointVec q = JointVec::Zero();
  q(3) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(compute_arm_kinematics(model_.arms[0], q, JointVec::Zero(), k),
            KinematicsStatus::kNonFiniteInput);
  EXPECT_EQ(compute_arm_kinematics(model_.arms[0], JointVec::Zero(),
                                   JointVec::Constant(std::numeric_limits<double>::infinity()), k),
            KinematicsStatus::kNonFiniteInput);
  EXPECT_EQ(k.x_task, TaskVec::Constant(42.0));
}

// The default file against the URDF chain it was taken from (yumi_description yumi.urdf),
// composed independently with 4x4 matrices: guards the transcription of the numbers.
TEST_F(Kinematics, GivenDefaultModelWhenComparedWithTheUrdfChainThenSamePose) {
  const auto H = [](const Vec3& xyz, const Vec3& rpy) {
    Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
    M.topLeftCorner<3, 3>() =
        (Eigen::AngleAxisd(rpy.z(), Vec3::UnitZ()) * Eigen::AngleAxisd(rpy.y(), Vec3::UnitY()) *
         Eigen::AngleAxisd(rpy.x(), Vec3::UnitX()))
            .toRotationMatrix();
    M.topRightCorner<3, 1>() = xyz;
    return M;
  };
  const double p2 = 1.57079632679;
  // URDF order of the chain: joint_1, joint_2, joint_7, joint_3, joint_4, joint_5, joint_6.
  const std::array<std::pair<Vec3, Vec3>, 6> common{{
      {Vec3(0.03, 0.0, 0.1), Vec3(p2, 0.0, 0.0)},
      {Vec3(-0.03, 0.17283, 0.0), Vec3(-p2, 0.0, 0.0)},
      {Vec3(-0.04188, 0.0, 0.07873), Vec3(p2, -p2, 0.0)},
      {Vec3(0.0405, 0.16461, 0.0), Vec3(-p2, 0.0, 0.0)},
      {Vec3(-0.027, 0.0, 0.10039), Vec3(p2, 0.0, 0.0)},
      {Vec3(0.027, 0.029, 0.0), Vec3(-p2, 0.0, 0.0)},
  }};
  const std::array<std::pair<Vec3, Vec3>, kArms> joint_1{{
      {Vec3(0.05355, 0.0725, 0.41492), Vec3(0.9781, -0.5716, 2.3180)},     // left
      {Vec3(0.05355, -0.0725, 0.41492), Vec3(-0.9795, -0.5682, -2.3155)},  // right
  }};
  std::mt19937 rng(kBaseSeed + 19u);
  for (int a = 0; a < kArms; ++a) {
    const ArmModel& arm = model_.arms[static_cast<std::size_t>(a)];
    for (int n = 0; n < 20; ++n) {
      SCOPED_TRACE("arm " + arm.name + " seed " + std::to_string(kBaseSeed + 19u) + " sample " +
                   std::to_string(n));
      const JointVec q = random_q(arm, rng);
      Eigen::Matrix4d M = H(joint_1[static_cast<std::size_t>(a)].first,
                            joint_1[static_cast<std::size_t>(a)].second);
      M = M * H(Vec3::Zero(), Vec3(0.0, 0.0, q(0)));
      for (int i = 1; i < kJoints; ++i) {
        const auto& [xyz, rpy] = common[static_cast<std::size_t>(i - 1)];
        M = M * H(xyz, rpy) * H(Vec3::Zero(), Vec3(0.0, 0.0, q(i)));
      }
      // Gripper base on the flange (7 mm, turned by pi), finger roots 83.7 mm further out.
      M = M * H(Vec3(0.0, 0.0, 0.007), Vec3(0.0, 0.0, kPi)) *
          H(Vec3(0.0, 0.0, 0.0837), Vec3::Zero());
      const ArmKinematics k = fk(arm, q);
      EXPECT_LT((k.T_world_tcp.matrix() - M).cwiseAbs().maxCoeff(), 1e-9);
    }
  }
}

// A planar chain with a closed form: every joint turns about z, origins 0.1 m apart along x.
TEST(KinematicsPlanar, GivenPlanarChainWhenComputedThenClosedFormPoseAndJacobian) {
  ArmModel arm;
  for (auto& j : arm.joints) {
    j.T_parent_joint = Eigen::Isometry3d::Identity();
    j.T_parent_joint.translation() = Vec3(0.1, 0.0, 0.0);
    j.axis = Vec3::UnitZ();
  }
  arm.T_last_tcp.translation() = Vec3(0.1, 0.0, 0.0);
  arm.T_world_base.translation() = Vec3(1.0, 2.0, 3.0);
  JointVec q;
  q << 0.3, -0.2, 0.5, 0.1, -0.4, 0.25, 0.6;
  ArmKinematics k;
  EXPECT_NE(compute_arm_kinematics(arm, q, JointVec::Zero(), k), KinematicsStatus::kNonFiniteInput);
  // TCP = base + 0.1 [1 0 0] + sum_i 0.1 [cos(q_1 + .. + q_i), sin(..), 0].
  Vec3 p(1.1, 2.0, 3.0);
  double angle = 0.0;
  for (int i = 0; i < kJoints; ++i) {
    angle += q(i);
    p += 0.1 * Vec3(std::cos(angle), std::sin(angle), 0.0);
  }
  EXPECT_TRUE(k.T_world_tcp.translation().isApprox(p, 1e-12));
  EXPECT_NEAR(k.x_task(5), wrap(q.sum()), 1e-12);  // psi = total rotation about z
  EXPECT_NEAR(k.x_task(3), 0.0, 1e-12);
  EXPECT_NEAR(k.x_task(4), 0.0, 1e-12);
  // Column j of the linear Jacobian: z x (p - r_j).
  const Vec3 r_3 = k.links[2].r_start_m;
  const Vec3 J_col_2 = k.J_tcp.block<3, 1>(0, 2);
  EXPECT_TRUE(J_col_2.isApprox(Vec3::UnitZ().cross(p - r_3), 1e-12));
  for (int j = 0; j < kJoints; ++j) {
    const Vec3 J_w = k.J_tcp.col(j).tail<3>();
    EXPECT_TRUE(J_w.isApprox(Vec3::UnitZ(), 1e-12));
  }
  // All points lie in the plane z = 3, so the shoulder-wrist line is horizontal and the elbow
  // is in the same horizontal plane: the swivel is 0 or pi.
  EXPECT_NEAR(std::abs(std::cos(k.x_task(6))), 1.0, 1e-9);
}

// ---- swivel angle, eq. (2.1), reference cases of section 2.3.4 ----

TEST(Swivel, GivenWristOnYAndElbowOnNegativeXWhenComputedThenZero) {
  // "a swivel angle of 0 is obtained if the elbow lies in the negative x semi axis"
  const SwivelAngle sw =
      swivel_angle(Vec3::Zero(), Vec3(-0.3, 0.0, 0.0), Vec3(0.0, 0.5, 0.0), Vec3::UnitZ());
  EXPECT_FALSE(sw.degenerate);
  EXPECT_NEAR(sw.sw_rad, 0.0, 1e-12);
  // The elbow anywhere on the x-y plane with negative x (not only on the axis).
  EXPECT_NEAR(
      swivel_angle(Vec3::Zero(), Vec3(-0.3, 0.2, 0.0), Vec3(0.0, 0.5, 0.0), Vec3::UnitZ()).sw_rad,
      0.0, 1e-12);
}

TEST(Swivel, GivenWristOnYAndElbowOnPositiveXWhenComputedThenPi) {
  // "a swivel angle of pi is obtained if the elbow lies in the positive x semi axis"
  EXPECT_NEAR(
      swivel_angle(Vec3::Zero(), Vec3(0.3, 0.0, 0.0), Vec3(0.0, 0.5, 0.0), Vec3::UnitZ()).sw_rad,
      kPi, 1e-12);
  EXPECT_NEAR(
      swivel_angle(Vec3::Zero(), Vec3(0.3, -0.1, 0.0), Vec3(0.0, 0.5, 0.0), Vec3::UnitZ()).sw_rad,
      kPi, 1e-12);
}

TEST(Swivel, GivenElbowBelowOrAboveTheShoulderWristLineThenHalfPiOrThreeHalfPi) {
  EXPECT_NEAR(
      swivel_angle(Vec3::Zero(), Vec3(0.0, 0.2, -0.3), Vec3(0.0, 0.5, 0.0), Vec3::UnitZ()).sw_rad,
      kPi / 2, 1e-12);
  EXPECT_NEAR(
      swivel_angle(Vec3::Zero(), Vec3(0.0, 0.2, 0.3), Vec3(0.0, 0.5, 0.0), Vec3::UnitZ()).sw_rad,
      3 * kPi / 2, 1e-12);
}

TEST(Swivel, GivenElbowTurnedAboutTheShoulderWristLineThenSwivelChangesByTheSameAngle) {
  // Turning the elbow by alpha about w = y (right-handed) takes -x to [-cos a, 0, sin a]; eq.
  // (2.1) then gives sw = -alpha (mod 2 pi): the swivel measures that rotation, with the
  // opposite sign to a right-handed turn about W - O.
  for (double alpha = -3.0; alpha <= 3.0; alpha += 0.25) {
    const Vec3 e = 0.3 * Vec3(-std::cos(alpha), 0.0, std::sin(alpha));
    const SwivelAngle sw = swivel_angle(Vec3::Zero(), e, Vec3(0.0, 0.5, 0.0), Vec3::UnitZ());
    EXPECT_NEAR(wrap(sw.sw_rad + alpha), 0.0, 1e-12) << "alpha " << alpha;
  }
}

TEST(Swivel, GivenRigidMotionAboutZWhenComputedThenUnchanged) {
  std::mt19937 rng(kBaseSeed + 11u);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int n = 0; n < 100; ++n) {
    SCOPED_TRACE("seed " + std::to_string(kBaseSeed + 11u) + " sample " + std::to_string(n));
    const Vec3 O(u(rng), u(rng), u(rng));
    const Vec3 E(u(rng), u(rng), u(rng));
    const Vec3 W(u(rng), u(rng), u(rng));
    const Mat3 Rz = Eigen::AngleAxisd(3.0 * u(rng), Vec3::UnitZ()).toRotationMatrix();
    const Vec3 t(u(rng), u(rng), u(rng));
    const SwivelAngle a = swivel_angle(O, E, W, Vec3::UnitZ());
    const SwivelAngle b = swivel_angle(Rz * O + t, Rz * E + t, Rz * W + t, Vec3::UnitZ());
    EXPECT_NEAR(wrap(a.sw_rad - b.sw_rad), 0.0, 1e-9);
  }
}

TEST(Swivel, GivenUndefinedGeometryWhenComputedThenDegenerateFiniteAndZeroRow) {
  const PointJacobian J = PointJacobian::Constant(0.1);
  JointRow row = JointRow::Constant(5.0);
  // Elbow on the shoulder-wrist line (arm stretched).
  SwivelAngle s = swivel_jacobian(Vec3::Zero(), Vec3(0.0, 0.2, 0.0), Vec3(0.0, 0.5, 0.0),
                                  Vec3::UnitZ(), J, J, J, row);
  EXPECT_TRUE(s.degenerate);
  EXPECT_TRUE(std::isfinite(s.sw_rad));
  EXPECT_EQ(row, JointRow::Zero());
  // Wrist straight above the shoulder: w parallel to z.
  row.setConstant(5.0);
  s = swivel_jacobian(Vec3::Zero(), Vec3(0.2, 0.0, 0.2), Vec3(0.0, 0.0, 0.5), Vec3::UnitZ(), J, J,
                      J, row);
  EXPECT_TRUE(s.degenerate);
  EXPECT_EQ(row, JointRow::Zero());
  // Wrist on the shoulder.
  s = swivel_angle(Vec3::Zero(), Vec3(0.2, 0.0, 0.0), Vec3::Zero(), Vec3::UnitZ());
  EXPECT_TRUE(s.degenerate);
  EXPECT_TRUE(std::isfinite(s.sw_rad));
}

TEST(Swivel, GivenRandomPointsAndJacobiansWhenDifferencedThenRowMatches) {
  // Points moving linearly with q: r(q) = r0 + J q, so the row must equal d sw / d q.
  std::mt19937 rng(kBaseSeed + 13u);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int n = 0; n < 200; ++n) {
    SCOPED_TRACE("seed " + std::to_string(kBaseSeed + 13u) + " sample " + std::to_string(n));
    const Vec3 O(u(rng), u(rng), u(rng));
    const Vec3 E(u(rng), u(rng), u(rng));
    const Vec3 W(u(rng), u(rng), u(rng));
    const Vec3 z = Vec3(0.2 * u(rng), 0.2 * u(rng), 1.0).normalized();
    PointJacobian J_O, J_E, J_W;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < kJoints; ++c) {
        J_O(r, c) = u(rng);
        J_E(r, c) = u(rng);
        J_W(r, c) = u(rng);
      }
    }
    JointRow row;
    const SwivelAngle s = swivel_jacobian(O, E, W, z, J_O, J_E, J_W, row);
    if (s.radius_m < 0.05) continue;
    for (int c = 0; c < kJoints; ++c) {
      const double sp =
          swivel_angle(O + kH * J_O.col(c), E + kH * J_E.col(c), W + kH * J_W.col(c), z).sw_rad;
      const double sm =
          swivel_angle(O - kH * J_O.col(c), E - kH * J_E.col(c), W - kH * J_W.col(c), z).sw_rad;
      EXPECT_NEAR(row(c), wrap(sp - sm) / (2 * kH), 1e-5 * (1.0 + std::abs(row(c))));
    }
  }
}

// ---- Euler angles ----

TEST(Euler, GivenRandomRotationsWhenRoundTrippedThenSameRotationAndRanges) {
  std::mt19937 rng(kBaseSeed + 17u);
  std::normal_distribution<double> g(0.0, 1.0);
  for (int n = 0; n < 500; ++n) {
    SCOPED_TRACE("seed " + std::to_string(kBaseSeed + 17u) + " sample " + std::to_string(n));
    const Mat3 R =
        Eigen::Quaterniond(g(rng), g(rng), g(rng), g(rng)).normalized().toRotationMatrix();
    const Vec3 e = euler_xyz_from_rotation(R);
    EXPECT_TRUE(rotation_from_euler_xyz(e).isApprox(R, 1e-12));
    EXPECT_LE(std::abs(e.y()), kPi / 2 + 1e-12);
  }
}

TEST(Euler, GivenKnownAnglesWhenConvertedThenRotationsAboutMovingAxes) {
  // R = Rx(phi) Ry(theta) Rz(psi).
  const Vec3 e(0.3, -0.4, 1.1);
  const Mat3 R = Eigen::AngleAxisd(0.3, Vec3::UnitX()).toRotationMatrix() *
                 Eigen::AngleAxisd(-0.4, Vec3::UnitY()).toRotationMatrix() *
                 Eigen::AngleAxisd(1.1, Vec3::UnitZ()).toRotationMatrix();
  EXPECT_TRUE(rotation_from_euler_xyz(e).isApprox(R, 1e-15));
  EXPECT_TRUE(euler_xyz_from_rotation(R).isApprox(e, 1e-12));
}

TEST(Euler, GivenGimbalLockWhenConvertedThenPsiZeroAndSameRotation) {
  for (double theta : {kPi / 2, -kPi / 2}) {
    const Mat3 R = rotation_from_euler_xyz(Vec3(0.7, theta, 0.4));
    const Vec3 e = euler_xyz_from_rotation(R);
    EXPECT_NEAR(e.z(), 0.0, 1e-12);
    EXPECT_TRUE(rotation_from_euler_xyz(e).isApprox(R, 1e-9));
  }
}

TEST(Euler, GivenEulerRatesWhenMappedThenAngularVelocityOfTheRotation) {
  const Vec3 e(0.4, 0.9, -2.0);
  const Vec3 e_dot(0.3, -0.7, 1.2);
  const Vec3 w_fd = rotation_difference(rotation_from_euler_xyz(e + kH * e_dot),
                                        rotation_from_euler_xyz(e - kH * e_dot)) /
                    (2 * kH);
  EXPECT_LT((euler_xyz_rate_matrix(e) * e_dot - w_fd).norm(), 1e-8);
}

TEST(OrientationError, GivenSmallRotationWhenComputedThenItsRotationVectorInWorld) {
  const Mat3 R = rotation_from_euler_xyz(Vec3(0.2, 0.1, -0.3));
  const Vec3 delta(0.01, -0.02, 0.015);
  const Mat3 R_ref = Eigen::AngleAxisd(delta.norm(), delta.normalized()).toRotationMatrix() * R;
  EXPECT_TRUE(orientation_error(R_ref, R).isApprox(delta, 1e-12));
  EXPECT_LT(orientation_error(R, R).norm(), 1e-12);
}

}  // namespace
}  // namespace tcss::control

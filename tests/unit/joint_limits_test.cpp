// Unit and property tests of the section-6.2.1 joint velocity bounds (control/joint_limits.hpp).
#include "control/joint_limits.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <random>

namespace tcss::control {
namespace {

constexpr double kDt = 0.004;

KinematicLimits limits() {
  KinematicLimits l;
  l.q_min_rad = -2.0;
  l.q_max_rad = 2.0;
  l.qd_min_radps = -1.5;
  l.qd_max_radps = 1.5;
  l.qdd_min_radps2 = -5.0;
  l.qdd_max_radps2 = 5.0;
  return l;
}

TEST(KinematicLimits, FarFromLimitsTheVelocityAndAccelerationBandsApply) {
  // GIVEN a joint at rest in the middle of its range
  VelocityBounds b;
  // WHEN the bounds are computed THEN they are ±q̈_max·Δt around the current velocity
  ASSERT_EQ(next_velocity_bounds(limits(), 0.0, 0.0, kDt, b), JointBoundStatus::kOk);
  EXPECT_NEAR(b.lo_radps, -0.02, 1e-15);
  EXPECT_NEAR(b.hi_radps, 0.02, 1e-15);
  // AND at full speed the velocity limit caps the band
  ASSERT_EQ(next_velocity_bounds(limits(), 0.0, 1.5, kDt, b), JointBoundStatus::kOk);
  EXPECT_NEAR(b.lo_radps, 1.48, 1e-15);
  EXPECT_NEAR(b.hi_radps, 1.5, 1e-15);
}

TEST(KinematicLimits, BrakingBoundLeavesRoomToStop) {
  // GIVEN distances s to the limit and a deceleration a
  const double a = 5.0;
  for (double s : {0.0, 1e-6, 0.01, 0.1, 0.5}) {
    const double v = braking_velocity_limit(s, a, kDt);
    // THEN vΔt + v²/(2a) = s (the bound is tight) and v ≥ 0
    EXPECT_GE(v, 0.0);
    EXPECT_NEAR(v * kDt + v * v / (2.0 * a), s, 1e-14) << "s " << s;
  }
  EXPECT_EQ(braking_velocity_limit(-0.1, a, kDt), 0.0);
  // AND close to q_max with high speed the upper bound is the braking one (Fig. 6.1)
  VelocityBounds b;
  const double q = 2.0 - 0.05;
  ASSERT_EQ(next_velocity_bounds(limits(), q, 0.7, kDt, b), JointBoundStatus::kOk);
  EXPECT_NEAR(b.hi_radps, braking_velocity_limit(0.05, 5.0, kDt), 1e-15);
  EXPECT_LT(b.hi_radps, 0.7);
}

TEST(KinematicLimits, StateOutsideTheRegionBrakesAsHardAsAllowed) {
  // GIVEN a joint too fast to stop before q_max
  VelocityBounds b;
  EXPECT_EQ(next_velocity_bounds(limits(), 1.99, 1.5, kDt, b), JointBoundStatus::kBrakingOnly);
  // THEN the only velocity offered is the strongest deceleration
  EXPECT_NEAR(b.lo_radps, 1.5 - 5.0 * kDt, 1e-15);
  EXPECT_EQ(b.lo_radps, b.hi_radps);
}

TEST(KinematicLimits, MalformedLimitsAreRejected) {
  VelocityBounds b;
  KinematicLimits l = limits();
  l.q_min_rad = 3.0;
  EXPECT_EQ(next_velocity_bounds(l, 0.0, 0.0, kDt, b), JointBoundStatus::kInvalidLimits);
  EXPECT_EQ(next_velocity_bounds(limits(), 0.0, 0.0, 0.0, b), JointBoundStatus::kInvalidLimits);
  EXPECT_EQ(next_velocity_bounds(limits(), std::nan(""), 0.0, kDt, b),
            JointBoundStatus::kInvalidLimits);
}

/// Asymmetric random limits around zero for seven joints.
std::array<KinematicLimits, 7> random_asymmetric_limits(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  std::array<KinematicLimits, 7> lim{};
  for (auto& l : lim) {
    l.q_min_rad = -1.0 - std::abs(uni(rng));
    l.q_max_rad = 1.0 + std::abs(uni(rng));
    l.qd_min_radps = -0.5 - std::abs(uni(rng));
    l.qd_max_radps = 0.5 + std::abs(uni(rng));
    l.qdd_min_radps2 = -2.0 - 3.0 * std::abs(uni(rng));
    l.qdd_max_radps2 = 2.0 + 3.0 * std::abs(uni(rng));
  }
  return lim;
}

TEST(KinematicLimits, LongRandomRunsNeverLeaveTheLimits) {
  // GIVEN joints driven by random evasive velocities, often pushed hard toward a limit, and
  // asymmetric limits
  const std::uint64_t seed = 6021;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  const std::array<KinematicLimits, 7> lim = random_asymmetric_limits(rng);
  Eigen::Matrix<double, 7, 1> q = Eigen::Matrix<double, 7, 1>::Zero();
  Eigen::Matrix<double, 7, 1> qd = Eigen::Matrix<double, 7, 1>::Zero();
  Eigen::Matrix<double, 7, 1> lb;
  Eigen::Matrix<double, 7, 1> ub;
  Eigen::Matrix<double, 7, 1> target = Eigen::Matrix<double, 7, 1>::Zero();
  double closest_rad = 1e9;  // how near any joint came to a limit
  for (int k = 0; k < 200000; ++k) {
    if (k % 500 == 0) {
      for (int j = 0; j < 7; ++j)
        target(j) = 5.0 * uni(rng);  // beyond the velocity limits
    }
    // WHEN the commanded velocity is the target clamped to the bounds (what the QP does for a
    // diagonal cost)
    ASSERT_EQ(next_velocity_bounds(lim, q, qd, kDt, lb, ub), JointBoundStatus::kOk)
        << "seed " << seed << " step " << k;
    const Eigen::Matrix<double, 7, 1> qd_next = target.cwiseMax(lb).cwiseMin(ub);
    // THEN position, velocity and acceleration limits hold
    for (int j = 0; j < 7; ++j) {
      const double acc = (qd_next(j) - qd(j)) / kDt;
      ASSERT_GE(acc, lim[j].qdd_min_radps2 - 1e-9) << "seed " << seed << " step " << k;
      ASSERT_LE(acc, lim[j].qdd_max_radps2 + 1e-9) << "seed " << seed << " step " << k;
      ASSERT_GE(qd_next(j), lim[j].qd_min_radps) << "seed " << seed << " step " << k;
      ASSERT_LE(qd_next(j), lim[j].qd_max_radps) << "seed " << seed << " step " << k;
    }
    q += qd_next * kDt;
    qd = qd_next;
    for (int j = 0; j < 7; ++j) {
      ASSERT_GE(q(j), lim[j].q_min_rad - 1e-12) << "seed " << seed << " step " << k;
      ASSERT_LE(q(j), lim[j].q_max_rad + 1e-12) << "seed " << seed << " step " << k;
      closest_rad = std::min({closest_rad, q(j) - lim[j].q_min_rad, lim[j].q_max_rad - q(j)});
    }
  }
  // AND the run really pressed the joints against their limits
  EXPECT_LT(closest_rad, 1e-3) << "seed " << seed;
}

TEST(KinematicLimits, SecondOrderRandomRunsNeverLeaveTheLimits) {
  // GIVEN the trapezoidal integration of the second-order laws (6.11)-(6.12) and joints pushed
  // toward their limits by random accelerations
  const std::uint64_t seed = 7177;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  const std::array<KinematicLimits, 7> lim = random_asymmetric_limits(rng);
  Eigen::Matrix<double, 7, 1> q = Eigen::Matrix<double, 7, 1>::Zero();
  Eigen::Matrix<double, 7, 1> qd = Eigen::Matrix<double, 7, 1>::Zero();
  Eigen::Matrix<double, 7, 1> lb;
  Eigen::Matrix<double, 7, 1> ub;
  Eigen::Matrix<double, 7, 1> target = Eigen::Matrix<double, 7, 1>::Zero();
  double closest_rad = 1e9;
  for (int k = 0; k < 200000; ++k) {
    if (k % 500 == 0) {
      for (int j = 0; j < 7; ++j)
        target(j) = 20.0 * uni(rng);  // beyond the acceleration limits
    }
    // WHEN the commanded acceleration is the target clamped to the bounds
    const JointBoundStatus st = next_acceleration_bounds(lim, q, qd, kDt, lb, ub);
    if (st != JointBoundStatus::kOk) {
      for (int j = 0; j < 7; ++j) {
        VelocityBounds b;
        if (next_acceleration_bounds(lim[j], q(j), qd(j), kDt, b) != JointBoundStatus::kOk)
          ADD_FAILURE() << "joint " << j << " q " << q(j) << " qd " << qd(j) << " lim "
                        << lim[j].q_min_rad << " " << lim[j].q_max_rad << " " << lim[j].qd_min_radps
                        << " " << lim[j].qd_max_radps << " " << lim[j].qdd_min_radps2 << " "
                        << lim[j].qdd_max_radps2;
      }
    }
    ASSERT_EQ(st, JointBoundStatus::kOk) << "seed " << seed << " step " << k;
    const Eigen::Matrix<double, 7, 1> qdd = target.cwiseMax(lb).cwiseMin(ub);
    const Eigen::Matrix<double, 7, 1> qd_next = qd + qdd * kDt;
    // THEN acceleration, velocity and position limits hold
    for (int j = 0; j < 7; ++j) {
      ASSERT_GE(qdd(j), lim[j].qdd_min_radps2) << "seed " << seed << " step " << k;
      ASSERT_LE(qdd(j), lim[j].qdd_max_radps2) << "seed " << seed << " step " << k;
      ASSERT_GE(qd_next(j), lim[j].qd_min_radps - 1e-12) << "seed " << seed << " step " << k;
      ASSERT_LE(qd_next(j), lim[j].qd_max_radps + 1e-12) << "seed " << seed << " step " << k;
    }
    q += 0.5 * kDt * (qd + qd_next);
    qd = qd_next;
    for (int j = 0; j < 7; ++j) {
      ASSERT_GE(q(j), lim[j].q_min_rad - 1e-12) << "seed " << seed << " step " << k;
      ASSERT_LE(q(j), lim[j].q_max_rad + 1e-12) << "seed " << seed << " step " << k;
      closest_rad = std::min({closest_rad, q(j) - lim[j].q_min_rad, lim[j].q_max_rad - q(j)});
    }
  }
  EXPECT_LT(closest_rad, 1e-3) << "seed " << seed;
}

TEST(KinematicLimits, SharesKeepTheRegionInvariantAndTheSpeedCapped) {
  // GIVEN asymmetric limits planned with half the deceleration and half the velocity (the QP
  // law's viability margin) and joints pushed toward their limits, in both integrations
  for (const bool second : {false, true}) {
    const std::uint64_t seed = second ? 9311 : 9310;
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> uni(-1.0, 1.0);
    std::array<KinematicLimits, 7> lim = random_asymmetric_limits(rng);
    for (auto& l : lim) {
      l.braking_share = 0.5;
      l.velocity_share = 0.5;
    }
    Eigen::Matrix<double, 7, 1> q = Eigen::Matrix<double, 7, 1>::Zero();
    Eigen::Matrix<double, 7, 1> qd = Eigen::Matrix<double, 7, 1>::Zero();
    Eigen::Matrix<double, 7, 1> lb;
    Eigen::Matrix<double, 7, 1> ub;
    Eigen::Matrix<double, 7, 1> target = Eigen::Matrix<double, 7, 1>::Zero();
    double closest_rad = 1e9;
    for (int k = 0; k < 100000; ++k) {
      if (k % 500 == 0) {
        for (int j = 0; j < 7; ++j)
          target(j) = 20.0 * uni(rng);
      }
      // WHEN the command is the target clamped to the bounds
      const JointBoundStatus st = second ? next_acceleration_bounds(lim, q, qd, kDt, lb, ub)
                                         : next_velocity_bounds(lim, q, qd, kDt, lb, ub);
      ASSERT_EQ(st, JointBoundStatus::kOk) << "seed " << seed << " step " << k;
      Eigen::Matrix<double, 7, 1> qd_next;
      if (second) {
        qd_next = qd + target.cwiseMax(lb).cwiseMin(ub) * kDt;
        q += 0.5 * kDt * (qd + qd_next);
      } else {
        qd_next = target.cwiseMax(lb).cwiseMin(ub);
        q += qd_next * kDt;
      }
      // THEN every limit holds and the speed stays within the shared velocity limits
      for (int j = 0; j < 7; ++j) {
        const auto& l = lim[static_cast<std::size_t>(j)];
        const double acc = (qd_next(j) - qd(j)) / kDt;
        ASSERT_GE(acc, l.qdd_min_radps2 - 1e-9) << "seed " << seed << " step " << k;
        ASSERT_LE(acc, l.qdd_max_radps2 + 1e-9) << "seed " << seed << " step " << k;
        ASSERT_GE(qd_next(j), 0.5 * l.qd_min_radps - 1e-12) << "seed " << seed << " step " << k;
        ASSERT_LE(qd_next(j), 0.5 * l.qd_max_radps + 1e-12) << "seed " << seed << " step " << k;
        ASSERT_GE(q(j), l.q_min_rad - 1e-12) << "seed " << seed << " step " << k;
        ASSERT_LE(q(j), l.q_max_rad + 1e-12) << "seed " << seed << " step " << k;
        closest_rad = std::min({closest_rad, q(j) - l.q_min_rad, l.q_max_rad - q(j)});
      }
      qd = qd_next;
    }
    // AND the joints still reach their limits
    EXPECT_LT(closest_rad, 1e-3) << "seed " << seed;
  }
  // AND a joint faster than the shared limit slows down with the shared deceleration only
  KinematicLimits l = limits();
  l.braking_share = 0.5;
  l.velocity_share = 0.5;
  VelocityBounds b;
  ASSERT_EQ(next_velocity_bounds(l, 0.0, 1.2, kDt, b), JointBoundStatus::kOk);
  EXPECT_NEAR(b.hi_radps, 1.2 + 0.5 * l.qdd_min_radps2 * kDt, 1e-12);
  // AND the shares must lie in (0, 1]
  l.velocity_share = 0.0;
  EXPECT_EQ(next_velocity_bounds(l, 0.0, 0.0, kDt, b), JointBoundStatus::kInvalidLimits);
}

}  // namespace
}  // namespace tcss::control

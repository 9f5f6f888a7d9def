// Unit and property tests of the section-6.2.1 joint velocity bounds (control/joint_limits.hpp).
#include "control/joint_limits.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <bit>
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

// next_acceleration_bounds leaves out the braking limits that cannot bind. Against the bounds
// with every braking limit computed (eq. (6.2) and Fig. 6.1 written out here in full): the
// same status and the same numbers, bit for bit, on random states inside, near and outside
// the limits, with and without the viability shares.
JointBoundStatus acceleration_bounds_in_full(const KinematicLimits& l, double q, double qd,
                                             double dt, VelocityBounds& out) {
  const double acc_lo = qd + l.qdd_min_radps2 * dt;
  const double acc_hi = qd + l.qdd_max_radps2 * dt;
  const double half = 0.5 * dt;
  double lo = std::max({l.qd_min_radps, (l.q_min_rad - q) / half - qd, acc_lo});
  double hi = std::min({l.qd_max_radps, (l.q_max_rad - q) / half - qd, acc_hi});
  hi = std::min(hi, braking_velocity_limit(l.q_max_rad - q - half * qd, -l.qdd_min_radps2, half));
  lo = std::max(lo, -braking_velocity_limit(q - l.q_min_rad + half * qd, l.qdd_max_radps2, half));
  if (l.velocity_share < 1.0) {
    const double slow_lo = qd + l.braking_share * l.qdd_min_radps2 * dt;
    const double slow_hi = qd + l.braking_share * l.qdd_max_radps2 * dt;
    hi = std::min(hi, std::max(l.velocity_share * l.qd_max_radps, slow_lo));
    lo = std::max(lo, std::min(l.velocity_share * l.qd_min_radps, slow_hi));
  }
  if (l.braking_share < 1.0) {
    const double s = l.braking_share;
    hi = std::min(hi, std::max(braking_velocity_limit(l.q_max_rad - q - half * qd,
                                                      -s * l.qdd_min_radps2, half),
                               acc_lo));
    lo = std::max(lo, std::min(-braking_velocity_limit(q - l.q_min_rad + half * qd,
                                                       s * l.qdd_max_radps2, half),
                               acc_hi));
  }
  if (lo > hi && lo - hi <= 1e-9) lo = hi;
  if (lo <= hi) {
    out.lo_radps = std::clamp((lo - qd) / dt, l.qdd_min_radps2, l.qdd_max_radps2);
    out.hi_radps = std::clamp((hi - qd) / dt, l.qdd_min_radps2, l.qdd_max_radps2);
    if (out.lo_radps > out.hi_radps) out.lo_radps = out.hi_radps;
    return JointBoundStatus::kOk;
  }
  const double brake = std::clamp(-qd / dt, l.qdd_min_radps2, l.qdd_max_radps2);
  out.lo_radps = brake;
  out.hi_radps = brake;
  return JointBoundStatus::kBrakingOnly;
}

TEST(KinematicLimits, AccelerationBoundsEqualThoseWithEveryBrakingLimitComputed) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int near_limit = 0;
  for (int trial = 0; trial < 200000; ++trial) {
    KinematicLimits l = limits();
    l.braking_share = trial % 3 == 0 ? 1.0 : 0.2 + 0.8 * unit(rng);
    l.velocity_share = trial % 5 == 0 ? 1.0 : 0.3 + 0.7 * unit(rng);
    // Positions over the whole range and within a few millimetres of either limit (where the
    // braking limits bind), speeds up to past the limits.
    double q = -2.1 + 4.2 * unit(rng);
    if (trial % 2 == 1) {
      const double gap = 1e-6 + 0.05 * unit(rng) * unit(rng);
      q = trial % 4 == 1 ? l.q_max_rad - gap : l.q_min_rad + gap;
      ++near_limit;
    }
    const double qd = -1.8 + 3.6 * unit(rng);
    VelocityBounds got;
    VelocityBounds want;
    const JointBoundStatus s_got = next_acceleration_bounds(l, q, qd, kDt, got);
    const JointBoundStatus s_want = acceleration_bounds_in_full(l, q, qd, kDt, want);
    ASSERT_EQ(s_got, s_want) << "q " << q << " qd " << qd;
    ASSERT_EQ(std::bit_cast<std::uint64_t>(got.lo_radps),
              std::bit_cast<std::uint64_t>(want.lo_radps))
        << "q " << q << " qd " << qd << ": " << got.lo_radps << " vs " << want.lo_radps;
    ASSERT_EQ(std::bit_cast<std::uint64_t>(got.hi_radps),
              std::bit_cast<std::uint64_t>(want.hi_radps))
        << "q " << q << " qd " << qd << ": " << got.hi_radps << " vs " << want.hi_radps;
  }
  EXPECT_EQ(near_limit, 100000);
}

}  // namespace
}  // namespace tcss::control

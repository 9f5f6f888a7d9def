// Sizing rule (eq. 5.21) and obstacle reconstruction (eqs. 5.22-5.23) against analytic geometry.
#include "control/sensor_geometry.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

namespace {

using namespace tcss::control;

TEST(Sizing, GivenTheThesisGeometryThenFormulaValuesRoundedUp) {
  SizingInput in{0.10, 0.10, 0.20, 0.10, 0.10, 1, 1};
  SizingResult r;
  ASSERT_EQ(size_sensor_shell(in, r), SizingStatus::kOk);
  EXPECT_NEAR(r.n_sc_exact, 3.14159265358979 / std::atan(0.1 / (2 * (0.05 + 0.2))), 1e-12);
  EXPECT_EQ(r.n_sc, 16);  // 15.92 rounded up
  EXPECT_EQ(r.n_sl, 2);   // exactly 2: not rounded up to 3
  EXPECT_DOUBLE_EQ(r.n_sl_exact, 2.0);
}

TEST(Sizing, RoundedLayoutGuaranteesDetection) {
  // Property: with n_sc spots per ring the angular spacing is small enough to put n_pC spots on
  // an object of width w_obj (first line of eq. 5.21), and the rings are dense enough for n_pL.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.02, 0.5);
  for (int i = 0; i < 2000; ++i) {
    SizingInput in{u(rng), u(rng), u(rng), u(rng), u(rng), 1.0 + (i % 3), 1.0 + (i % 2)};
    SizingResult r;
    ASSERT_EQ(size_sensor_shell(in, r), SizingStatus::kOk);
    const double delta_alpha = 2 * 3.14159265358979 / r.n_sc;
    const double covered_w = 2 * (in.d_s_m / 2 + in.d_o_m) * std::tan(delta_alpha * in.n_pC / 2);
    EXPECT_LE(covered_w, in.w_obj_m * (1 + 1e-9)) << "seed 7, case " << i;
    const double delta_l = in.l_s_m / (r.n_sl - 1);
    EXPECT_LE(delta_l * in.n_pL, in.l_obj_m * (1 + 1e-9)) << "seed 7, case " << i;
    EXPECT_GE(r.n_sc, r.n_sc_exact - 1e-9);
    EXPECT_LT(r.n_sc, r.n_sc_exact + 1);
  }
}

TEST(Sizing, RejectsNonsense) {
  SizingResult r;
  EXPECT_EQ(size_sensor_shell({0, 0.1, 0.2, 0.1, 0.1, 1, 1}, r), SizingStatus::kInvalidInput);
  EXPECT_EQ(size_sensor_shell({0.1, 0.1, -0.2, 0.1, 0.1, 1, 1}, r), SizingStatus::kInvalidInput);
  EXPECT_EQ(size_sensor_shell({0.1, 0.1, 0.2, 0.1, 0.1, 0, 1}, r), SizingStatus::kInvalidInput);
  EXPECT_EQ(size_sensor_shell({0.1, NAN, 0.2, 0.1, 0.1, 1, 1}, r), SizingStatus::kInvalidInput);
}

Eigen::Matrix4d pose(const Eigen::Vector3d& axis, double angle, const Eigen::Vector3d& t) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
  T.topRightCorner<3, 1>() = t;
  return T;
}

TEST(Reconstruct, IdentityChainPutsTheObstacleOnTheBeam) {
  const Eigen::Matrix4d I = Eigen::Matrix4d::Identity();
  const Eigen::Vector3d r = reconstruct_obstacle(I, I, I, 0.42);
  EXPECT_TRUE(r.isApprox(Eigen::Vector3d(0, 0, 0.42)));
}

TEST(Reconstruct, MatchesTheSpotOriginPlusDistanceAlongItsWorldZ) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 500; ++i) {
    const Eigen::Matrix4d A =
        pose({u(rng), u(rng), u(rng) + 2}, 3 * u(rng), {u(rng), u(rng), u(rng)});
    const Eigen::Matrix4d B =
        pose({u(rng) + 2, u(rng), u(rng)}, 3 * u(rng), {u(rng), u(rng), u(rng)});
    const Eigen::Matrix4d C =
        pose({u(rng), u(rng) + 2, u(rng)}, 3 * u(rng), {u(rng), u(rng), u(rng)});
    const double d = 0.08 + 0.36 * (u(rng) + 1);
    const Eigen::Matrix4d W = A * B * C;  // world pose of the spot
    const Eigen::Vector3d expected = W.topRightCorner<3, 1>() + d * W.block<3, 1>(0, 2);
    EXPECT_LT((reconstruct_obstacle(A, B, C, d) - expected).norm(), 1e-12) << "seed 11, case " << i;
    // The obstacle lies exactly d from the spot origin.
    EXPECT_NEAR((reconstruct_obstacle(A, B, C, d) - W.topRightCorner<3, 1>()).norm(), d, 1e-12);
  }
}

}  // namespace

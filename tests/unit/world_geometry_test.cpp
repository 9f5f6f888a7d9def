// Ray casting of the simulated world and the simulated spot's sensor model.
#include "sim/world_geometry.hpp"

#include <gtest/gtest.h>

#include <random>

#include "sim/ir_spot_model.hpp"

namespace {

using namespace tcss::sim;

TEST(RayCast, SphereCapsuleAndBoxAgainstAnalyticDistances) {
  EXPECT_NEAR(ray_sphere({0, 0, 0}, {1, 0, 0}, {1, 0, 0}, 0.25), 0.75, 1e-12);
  EXPECT_EQ(ray_sphere({0, 0, 0}, {-1, 0, 0}, {1, 0, 0}, 0.25), kNoHit);
  // A vertical capsule (a standing person's torso) 1 m in front of the spot, radius 0.15.
  const Capsule torso{{1, 0, 0}, {1, 0, 1.5}, 0.15};
  EXPECT_NEAR(ray_capsule({0, 0, 0.8}, {1, 0, 0}, torso), 0.85, 1e-12);
  EXPECT_NEAR(ray_capsule({1, 0, 3}, {0, 0, -1}, torso), 3 - 1.5 - 0.15, 1e-12);  // cap
  EXPECT_EQ(ray_capsule({0, 0, 0.8}, {0, 1, 0}, torso), kNoHit);
  EXPECT_EQ(ray_capsule({1, 0, 0.5}, {1, 0, 0}, torso), 0.0);  // starts inside
  // A table top 0.8 m below, 1 m × 1 m × 4 cm.
  Box table;
  table.T_world_box.translation() = Vec3(0.5, 0, -0.8);
  table.half_extents_m = Vec3(0.5, 0.5, 0.02);
  EXPECT_NEAR(ray_box({0.5, 0, 0}, {0, 0, -1}, table), 0.78, 1e-12);
  EXPECT_EQ(ray_box({2.0, 0, 0}, {0, 0, -1}, table), kNoHit);
  // Rotated box: the hit distance does not depend on the frame it is described in.
  Box rot = table;
  rot.T_world_box.linear() = Eigen::AngleAxisd(0.7, Vec3::UnitZ()).toRotationMatrix();
  EXPECT_NEAR(ray_box({0.5, 0, 0}, {0, 0, -1}, rot), 0.78, 1e-12);
}

TEST(RayCast, CapsuleHitsLieOnTheSurfaceForRandomRays) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  int hits = 0;
  for (int i = 0; i < 5000; ++i) {
    const Capsule c{{u(rng), u(rng), u(rng)}, {u(rng), u(rng), u(rng)}, 0.05 + 0.2 * (u(rng) + 1)};
    const Vec3 o(3 * u(rng), 3 * u(rng), 3 * u(rng));
    // Aim near a random point of the axis so that most rays hit, some graze, some miss.
    const Vec3 aim = c.a + 0.5 * (u(rng) + 1) * (c.b - c.a) + 0.3 * Vec3(u(rng), u(rng), u(rng));
    const Vec3 d = (aim - o).normalized();
    const double t = ray_capsule(o, d, c);
    if (t == kNoHit || t == 0.0) continue;
    ++hits;
    EXPECT_NEAR(point_capsule_distance(o + t * d, c), 0.0, 1e-9) << "seed 3, ray " << i;
    // Nothing on the ray before t is inside the capsule.
    for (double f : {0.25, 0.5, 0.9, 0.999}) {
      EXPECT_GT(point_capsule_distance(o + f * t * d, c), -1e-12) << "seed 3, ray " << i;
    }
  }
  EXPECT_GT(hits, 2000);
}

TEST(SegmentDistance, MatchesBruteForce) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 500; ++i) {
    const Vec3 p0(u(rng), u(rng), u(rng)), p1(u(rng), u(rng), u(rng));
    const Vec3 q0(u(rng), u(rng), u(rng)), q1(u(rng), u(rng), u(rng));
    double brute = 1e9;
    for (int a = 0; a <= 200; ++a) {
      brute = std::min(brute, point_segment_distance(p0 + (a / 200.0) * (p1 - p0), q0, q1));
    }
    const double d = segment_segment_distance(p0, p1, q0, q1);
    EXPECT_LE(d, brute + 1e-12) << "seed 5, case " << i;
    EXPECT_GT(d, brute - 1e-2) << "seed 5, case " << i;
  }
}

TEST(SpotModel, RangeLimitsCodesNoiseAndPeriod) {
  namespace ir = tcss::drivers::ir_board;
  SpotModelParams p;
  Rng rng(42);
  EXPECT_EQ(spot_reading(kNoHit, p, rng), ir::kNothingInRange);
  EXPECT_EQ(spot_reading(0.81, p, rng), ir::kNothingInRange);
  EXPECT_EQ(spot_reading(0.05, p, rng), ir::kTooClose);
  double sum = 0;
  double sum2 = 0;
  constexpr int kN = 20000;
  for (int i = 0; i < kN; ++i) {
    const std::uint16_t r = spot_reading(0.4, p, rng);
    ASSERT_GE(r, ir::kRangeMinMm);
    ASSERT_LE(r, ir::kRangeMaxMm);
    sum += r;
    sum2 += static_cast<double>(r) * r;
  }
  const double mean = sum / kN;
  const double sd = std::sqrt(sum2 / kN - mean * mean);
  EXPECT_NEAR(mean, 400.0, 0.3);
  EXPECT_NEAR(sd, 2.0 + 4.0, 0.3);  // σ = 2 mm + 1 % of 400 mm
  for (int i = 0; i < 1000; ++i) {
    const auto t = next_period_ns(p, rng);
    ASSERT_GE(t, 28'000'000);
    ASSERT_LE(t, 48'000'000);
  }
  // Deterministic: the same seed gives the same readings.
  Rng a(7), b(7);
  for (int i = 0; i < 100; ++i)
    EXPECT_EQ(spot_reading(0.3, p, a), spot_reading(0.3, p, b));
}

}  // namespace

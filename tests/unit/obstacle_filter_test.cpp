// Known-obstacle filtering: points on the robot's own capsules or on a fixture are explained and
// discarded, points elsewhere are kept; the libccd verdict agrees with exact distances.
#include "control/obstacle_filter.hpp"

#include <gtest/gtest.h>

#include <random>

#include "alloc_counter.hpp"
#include "control/kinematics.hpp"
#include "control/robot_model.hpp"

namespace {

using namespace tcss::control;

struct Filter : ::testing::Test {
  void SetUp() override {
    const auto r =
        load_robot_model_file(std::string(TCSS_SOURCE_DIR) + "/config/robot/yumi.toml", model);
    ASSERT_TRUE(r.ok()) << r.message();
    std::array<JointVec, kArms> q{};
    std::array<JointVec, kArms> qd{};
    q[0] << 0.0, -1.2, 0.8, 0.3, 0.0, 0.6, 0.0;
    q[1] << 0.0, -1.2, -0.8, 0.3, 0.0, 0.6, 0.0;
    qd[0].setZero();
    qd[1].setZero();
    (void)compute_robot_kinematics(model, q, qd, arms);
    FixtureBox table;
    table.T_world_box.translation() = Vec3(0.45, 0.0, -0.05);
    table.half_extents_m = Vec3(0.3, 0.6, 0.02);
    cell.boxes[0] = table;
    cell.box_count = 1;
  }
  double exact_box_distance(const FixtureBox& b, const Vec3& p) const {
    const Vec3 l = b.T_world_box.inverse() * p;
    const Vec3 out = (l.cwiseAbs() - b.half_extents_m).cwiseMax(0.0);
    return out.norm();
  }
  double exact_arm_distance(const Vec3& p) const {
    double d = 1e9;
    for (const auto& a : arms) {
      for (const auto& l : a.links) {
        const Vec3 ab = l.r_end_m - l.r_start_m;
        const double s = ab.squaredNorm() < 1e-18
                             ? 0.0
                             : std::clamp((p - l.r_start_m).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
        d = std::min(d, (p - (l.r_start_m + s * ab)).norm() - l.radius_m);
      }
    }
    return d;
  }
  RobotModel model;
  std::array<ArmKinematics, kArms> arms{};
  WorkCell cell{};
};

TEST_F(Filter, ABeamHittingTheOwnArmIsDiscarded) {
  const LinkSegment& l = arms[0].links[3];
  const Vec3 mid = 0.5 * (l.r_start_m + l.r_end_m);
  const Vec3 n = (l.r_end_m - l.r_start_m).unitOrthogonal();
  EXPECT_EQ(classify_point(mid + l.radius_m * n, arms, cell, 0.03), PointVerdict::kOwnArm);
  EXPECT_EQ(classify_point(mid + (l.radius_m + 0.02) * n, arms, cell, 0.03), PointVerdict::kOwnArm);
}

TEST_F(Filter, ATableIsAFixtureAndItsEdgeIsHandledByTheTolerance) {
  // On the table top.
  EXPECT_EQ(classify_point({0.45, 0.3, -0.03}, arms, cell, 0.03), PointVerdict::kFixture);
  // 2 cm beyond the table's front edge (x = 0.75): within the 3 cm tolerance, explained.
  EXPECT_EQ(classify_point({0.77, 0.3, -0.05}, arms, cell, 0.03), PointVerdict::kFixture);
  // 5 cm beyond the edge: not explained, kept.
  EXPECT_EQ(classify_point({0.80, 0.3, -0.05}, arms, cell, 0.03), PointVerdict::kUnknownObstacle);
}

TEST_F(Filter, APersonStandingInFrontIsKept) {
  EXPECT_EQ(classify_point({0.6, 0.0, 0.5}, arms, cell, 0.03), PointVerdict::kUnknownObstacle);
}

TEST_F(Filter, VerdictAgreesWithExactDistancesOutsideAThinBand) {
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> ux(-0.2, 0.9), uy(-0.7, 0.7), uz(-0.2, 0.8);
  int explained = 0;
  int kept = 0;
  for (int i = 0; i < 4000; ++i) {
    const Vec3 p(ux(rng), uy(rng), uz(rng));
    const double d = std::min(exact_arm_distance(p), exact_box_distance(cell.boxes[0], p));
    if (std::abs(d - 0.03) < 1e-4) continue;  // GJK's own tolerance
    const bool ex = classify_point(p, arms, cell, 0.03) != PointVerdict::kUnknownObstacle;
    EXPECT_EQ(ex, d <= 0.03) << "seed 21, point " << i << " at distance " << d;
    (ex ? explained : kept)++;
  }
  EXPECT_GT(explained, 50);
  EXPECT_GT(kept, 1000);
}

TEST_F(Filter, WithinTheShellAroundContactLibccdDecides) {
  // Points within 1 mm of contact with a link, where classify_point asks libccd's GJK instead
  // of the closed-form distance. GJK's verdict follows the exact distance except in a band of
  // tens of µm around contact (its own tolerance; seen: 44 µm): at most 1 % disagree, none
  // farther than 0.1 mm from contact, and both verdicts occur.
  std::mt19937 rng(22);
  std::uniform_real_distribution<double> us(0.1, 0.9), uoff(1e-6, 9e-4), usign(-1.0, 1.0);
  std::normal_distribution<double> un(0.0, 1.0);
  int inside = 0;
  int outside = 0;
  int disagree = 0;
  for (int i = 0; i < 2000; ++i) {
    const auto& l = arms[static_cast<std::size_t>(i % 2)].links[static_cast<std::size_t>(i % 7)];
    const Vec3 ab = l.r_end_m - l.r_start_m;
    if (ab.norm() < 1e-3) continue;
    const Vec3 axis = ab.normalized();
    Vec3 n(un(rng), un(rng), un(rng));
    n = (n - n.dot(axis) * axis).normalized();
    const double sign = usign(rng) < 0.0 ? -1.0 : 1.0;
    const Vec3 p = l.r_start_m + us(rng) * ab + (l.radius_m + 0.03 + sign * uoff(rng)) * n;
    const double d = std::min(exact_arm_distance(p), exact_box_distance(cell.boxes[0], p)) - 0.03;
    if (std::abs(d) > 1e-3) continue;  // another body nearer
    const bool ex = classify_point(p, arms, cell, 0.03) != PointVerdict::kUnknownObstacle;
    if (ex != (d <= 0.0)) {
      ++disagree;
      EXPECT_LT(std::abs(d), 1e-4) << "seed 22, point " << i << " at " << d << " m from contact";
    }
    (ex ? inside : outside)++;
  }
  EXPECT_LE(disagree, (inside + outside) / 100);
  EXPECT_GT(inside, 300);
  EXPECT_GT(outside, 300);
}

// A "too close" reading (under the Sharp's 8 cm minimum) is explained by a known body on the
// first 8 cm of the beam, not by the point at 8 cm: the other arm 5 cm in front of a spot must
// not become a person 3 cm behind that arm's surface.
TEST_F(Filter, ATooCloseBeamBlockedByAnotherLinkIsExplained) {
  const LinkSegment& l = arms[1].links[3];
  const Vec3 mid = 0.5 * (l.r_start_m + l.r_end_m);
  const Vec3 axis = (l.r_end_m - l.r_start_m).normalized();
  const Vec3 n = axis.unitOrthogonal();
  const Vec3 e = axis.cross(n);
  // A spot 5 mm off the link's surface; beams at growing angles from the link's normal: those
  // that graze through the link and end, 8 cm out, clear of every body by more than the
  // tolerance are kept by the point test and explained by the beam test.
  const Vec3 spot = mid + (l.radius_m + 0.005) * n;
  ASSERT_GT(exact_arm_distance(spot), 0.004);
  int checked = 0;
  for (int i = 0; i < 900; ++i) {
    const double ang = i * M_PI / 1800.0;
    const Vec3 dir = -std::cos(ang) * n + std::sin(ang) * e;
    const Vec3 end = spot + 0.08 * dir;
    bool through = false;
    for (int k = 0; k <= 100; ++k)
      through |= exact_arm_distance(spot + 0.0008 * k * dir) < -0.001;
    if (!through || exact_arm_distance(end) < 0.012 ||
        exact_box_distance(cell.boxes[0], end) < 0.012)
      continue;
    ++checked;
    EXPECT_EQ(classify_point(end, arms, cell, 0.01), PointVerdict::kUnknownObstacle) << i;
    EXPECT_EQ(classify_beam(spot, end, 1, arms, cell, 0.01), PointVerdict::kOwnArm) << i;
  }
  EXPECT_GT(checked, 0);
  // Looking away from the link, nothing blocks the beam: a person within 8 cm, kept.
  EXPECT_EQ(classify_beam(spot, spot + 0.08 * n, 1, arms, cell, 0.01),
            PointVerdict::kUnknownObstacle);
}

TEST_F(Filter, ATooCloseBeamIgnoresTheShellItIsMountedOn) {
  // A spot on the surface of link 3 of the left arm, looking outwards into free space.
  const LinkSegment& l = arms[0].links[3];
  const Vec3 mid = 0.5 * (l.r_start_m + l.r_end_m);
  const Vec3 n = (l.r_end_m - l.r_start_m).unitOrthogonal();
  const Vec3 spot = mid + l.radius_m * n;
  const Vec3 end = spot + 0.08 * n;
  if (exact_arm_distance(end) > 0.05 && exact_box_distance(cell.boxes[0], end) > 0.05) {
    EXPECT_EQ(classify_beam(spot, end, 0, arms, cell, 0.03), PointVerdict::kUnknownObstacle);
  }
  // Looking down at the table 5 cm below: blocked by the fixture.
  const Vec3 above(0.45, 0.3, -0.03 + 0.05);
  EXPECT_EQ(classify_beam(above, above - Vec3(0, 0, 0.08), 0, arms, cell, 0.01),
            PointVerdict::kFixture);
}

// A spot that the other arm (or a fixture) covers: the simulated boards read "too close" when
// the beam starts inside that body, and the measured pose may put the spot a little inside or
// outside its surface. Within 1 cm of such a body (the pose's uncertainty, not the filter's
// tolerance) the reading is explained whichever way the beam looks; farther out, a beam looking
// away is not blocked by it.
TEST_F(Filter, ATooCloseSpotCoveredByTheOtherArmOrAFixtureIsExplained) {
  const LinkSegment& l = arms[1].links[3];
  const Vec3 mid = 0.5 * (l.r_start_m + l.r_end_m);
  const Vec3 n = (l.r_end_m - l.r_start_m).unitOrthogonal();
  const double tol = 0.03;
  for (const double off : {-0.02, -0.001, 0.0, 0.001, 0.005, 0.0099}) {
    const Vec3 spot = mid + (l.radius_m + off) * n;
    ASSERT_LT(std::abs(exact_arm_distance(spot) - off), 1e-9) << off;
    // On the left arm, looking straight away from the right arm's link 3.
    EXPECT_EQ(classify_beam(spot, spot + 0.08 * n, 0, arms, cell, tol), PointVerdict::kOwnArm)
        << off;
    // On the right arm itself, that link is its own (its shell or a neighbour's): looking away,
    // nothing blocks the beam.
    if (exact_box_distance(cell.boxes[0], spot + 0.08 * n) > 0.05) {
      EXPECT_EQ(classify_beam(spot, spot + 0.08 * n, 1, arms, cell, tol),
                PointVerdict::kUnknownObstacle)
          << off;
    }
  }
  // 1.5 and 2.5 cm off the other arm (within the filter's tolerance) and looking away: not
  // covered, the reading is kept.
  for (const double off : {0.015, 0.025}) {
    const Vec3 out = mid + (l.radius_m + off) * n;
    EXPECT_EQ(classify_beam(out, out + 0.08 * n, 0, arms, cell, tol),
              PointVerdict::kUnknownObstacle)
        << off;
  }
  // A spot just inside the table, or 5 mm above it, looking up: covered by the fixture.
  for (const double z : {-0.035, -0.025}) {
    const Vec3 spot(0.45, 0.4, z);
    EXPECT_EQ(classify_beam(spot, spot + Vec3(0, 0, 0.08), 0, arms, cell, tol),
              PointVerdict::kFixture)
        << z;
  }
  // 2 cm above it, looking up: not covered, a hand there is kept.
  const Vec3 up(0.45, 0.4, -0.03 + 0.02);
  ASSERT_GT(exact_arm_distance(up), 0.15);
  EXPECT_EQ(classify_beam(up, up + Vec3(0, 0, 0.08), 0, arms, cell, tol),
            PointVerdict::kUnknownObstacle);
}

TEST_F(Filter, ClassifyingAllocatesNothing) {
  const tcss::test::AllocCounter counter;
  int n = 0;
  for (int i = 0; i < 96; ++i) {
    n += classify_point({0.1 + 0.005 * i, 0.0, 0.3}, arms, cell, 0.03) ==
         PointVerdict::kUnknownObstacle;
    n += classify_beam({0.1 + 0.005 * i, 0.0, 0.3}, {0.1 + 0.005 * i, 0.0, 0.38}, 0, arms, cell,
                       0.03) == PointVerdict::kUnknownObstacle;
  }
  EXPECT_EQ(counter.allocations(), 0);
  EXPECT_GT(n, 0);
}

}  // namespace

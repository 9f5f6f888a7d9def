// Scripted people of the simulated cell (docs/people.md).
#include "sim/people.hpp"

#include <gtest/gtest.h>

namespace {

using namespace tcss::sim;

TEST(People, WaypointsAreInterpolatedLinearlyAndHeldAtTheEnds) {
  PeopleScript s;
  const auto r = load_people_string(R"(
[[person]]
name = "walker"
height_m = 1.8
waypoints = [ { t_s = 1.0, xy_m = [2.0, 0.0] }, { t_s = 3.0, xy_m = [1.0, 1.0] },
              { t_s = 4.0, xy_m = [1.0, 2.0] } ]
)",
                                    "people.toml", s);
  ASSERT_TRUE(r.ok()) << r.message();
  ASSERT_EQ(s.people.size(), 1u);
  const PersonScript& p = s.people[0];
  Eigen::Vector2d xy;
  double yaw = 0.0;
  p.place(0.0, xy, yaw);
  EXPECT_TRUE(xy.isApprox(Eigen::Vector2d(2.0, 0.0)));
  p.place(2.0, xy, yaw);
  EXPECT_TRUE(xy.isApprox(Eigen::Vector2d(1.5, 0.5)));
  EXPECT_NEAR(yaw, std::atan2(1.0, -1.0), 1e-12);  // faces the way they walk
  p.place(3.5, xy, yaw);
  EXPECT_TRUE(xy.isApprox(Eigen::Vector2d(1.0, 1.5)));
  p.place(10.0, xy, yaw);
  EXPECT_TRUE(xy.isApprox(Eigen::Vector2d(1.0, 2.0)));
  // The skeleton stands on the floor at the feet and is as tall as asked.
  const PersonPose pose = p.at(2.0);
  double top = 0.0;
  for (int i = 0; i < pose.part_count; ++i) {
    top = std::max({top, pose.parts[i].a.z() + pose.parts[i].radius,
                    pose.parts[i].b.z() + pose.parts[i].radius});
  }
  EXPECT_NEAR(top, 1.8 * (1.63 + 0.11) / 1.75, 1e-9);
  EXPECT_NEAR(point_capsule_distance(Vec3(1.5, 0.5, 1.2), pose.parts[2]), -0.16 * 1.8 / 1.75,
              1e-9);  // the torso's axis
}

TEST(People, ConstantVelocityAndFixedYaw) {
  PeopleScript s;
  ASSERT_TRUE(load_people_string(R"(
[[person]]
start_xy_m = [1.5, 0.0]
velocity_mps = [-0.25, 0.0]
start_s = 2.0
yaw_rad = 0.5
[[person]]
waypoints = [ { t_s = 0, xy_m = [0.0, -1.0] } ]
)",
                                 "p.toml", s)
                  .ok());
  Eigen::Vector2d xy;
  double yaw = 0.0;
  s.people[0].place(1.0, xy, yaw);
  EXPECT_TRUE(xy.isApprox(Eigen::Vector2d(1.5, 0.0)));
  s.people[0].place(4.0, xy, yaw);
  EXPECT_TRUE(xy.isApprox(Eigen::Vector2d(1.0, 0.0)));
  EXPECT_DOUBLE_EQ(yaw, 0.5);
  WorldState w;
  s.world_at(4.0, w);
  EXPECT_EQ(w.person_count, 2);
  EXPECT_EQ(w.people[1].part_count, 6);
}

TEST(People, ErrorsNameTheLine) {
  const struct {
    const char* text;
    std::uint32_t line;
    const char* says;
  } cases[] = {
      {"[[person]]\nheight_m = 1.7\n", 1, "either waypoints"},
      {"[[person]]\nwaypoints = [ { t_s = 1, xy_m = [0, 0] },\n  { t_s = 1, xy_m = [1, 0] } ]\n", 3,
       "later than"},
      {"[[person]]\nstart_xy_m = [0, 0]\nvelocity_mps = [5, 0]\n", 3, "over 3 m/s"},
      {"[[person]]\nwaypoints = [ { t_s = 0, xy_m = [0, 0] } ]\nspeed = 1\n", 3, "unknown key"},
  };
  for (const auto& c : cases) {
    PeopleScript s;
    const auto r = load_people_string(c.text, "bad.toml", s);
    EXPECT_FALSE(r.ok()) << c.text;
    EXPECT_EQ(r.line, c.line) << r.message();
    EXPECT_NE(r.message().find(c.says), std::string::npos) << r.message();
  }
}

}  // namespace

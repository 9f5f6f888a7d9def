// The work-cell file (docs/work-cell.md): the default cell, every fixture kind, and errors
// that name file:line and say what to change.
#include "control/work_cell.hpp"

#include <gtest/gtest.h>

namespace {

using namespace tcss::control;

TEST(WorkCell, TheDefaultCellHoldsTheBench) {
  WorkCellConfig c;
  const auto r = load_work_cell_file(std::string(TCSS_SOURCE_DIR) + "/config/cell/default.toml", c);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(c.name, "default");
  EXPECT_DOUBLE_EQ(c.filter_tolerance_m, 0.03);
  ASSERT_EQ(c.cell.box_count, 1);
  EXPECT_EQ(c.fixture_names[0], "bench");
  // Top at z = 0, 4 cm thick: centre 2 cm below, half extents 0.6 x 0.8 x 0.02.
  EXPECT_TRUE(c.cell.boxes[0].T_world_box.translation().isApprox(Vec3(0.3, 0.0, -0.02)));
  EXPECT_TRUE(c.cell.boxes[0].half_extents_m.isApprox(Vec3(0.6, 0.8, 0.02)));
  EXPECT_TRUE(c.T_world_robot.isApprox(Eigen::Isometry3d::Identity()));
}

TEST(WorkCell, BoxesTablesAndTheRobotBase) {
  WorkCellConfig c;
  const auto r = load_work_cell_string(R"(
filter_tolerance_m = 0.05
robot_base = { xyz_m = [1.0, 0.5, 0.8], rpy_rad = [0.0, 0.0, 1.5707963267948966] }
[[table]]
top_center_m = [1.0, 0.0, 0.75]
size_m = [1.0, 2.0]
thickness_m = 0.05
yaw_rad = 1.5707963267948966
[[box]]
name = "feeder"
pose = { xyz_m = [0.6, -0.4, 0.9], rpy_rad = [0.0, 0.0, 0.0] }
half_extents_m = [0.1, 0.2, 0.15]
)",
                                       "cell.toml", c);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_DOUBLE_EQ(c.filter_tolerance_m, 0.05);
  ASSERT_EQ(c.cell.box_count, 2);
  EXPECT_EQ(c.fixture_names[0], "table1");
  EXPECT_EQ(c.fixture_names[1], "feeder");
  EXPECT_TRUE(c.cell.boxes[0].T_world_box.translation().isApprox(Vec3(1.0, 0.0, 0.725)));
  // The table's x size runs along world y after the quarter turn.
  const Vec3 x_axis = c.cell.boxes[0].T_world_box.linear().col(0);
  EXPECT_NEAR(x_axis.y(), 1.0, 1e-12);
  RobotModel model;
  ASSERT_TRUE(
      load_robot_model_file(std::string(TCSS_SOURCE_DIR) + "/config/robot/yumi.toml", model).ok());
  const Eigen::Isometry3d before = model.arms[0].T_world_base;
  apply_robot_base(c.T_world_robot, model);
  EXPECT_TRUE(model.arms[0].T_world_base.isApprox(c.T_world_robot * before));
}

struct BadCell {
  const char* text;
  std::uint32_t line;
  const char* says;
};

TEST(WorkCell, ErrorsNameTheLineAndSayWhatToChange) {
  const BadCell cases[] = {
      {"name = \"x\"\n[[box]]\npose = { xyz_m = [0, 0, 0] }\nhalf_extents_m = [0.1, -0.1, 0.1]\n",
       4, "must all be positive"},
      {"\n\ncolour = \"red\"\n", 3, "unknown key 'colour'"},
      {"[[table]]\ntop_center_m = [0, 0, 0]\nsize_m = [1, 1]\n", 1, "thickness_m"},
      {"filter_tolerance_m = 2\n", 1, "between 0 and 0.2"},
      {"robot_base = { xyz_m = [0, 0] }\n", 1, "array of 3 numbers"},
      {"[[box]\n", 1, "not valid TOML"},
      {"[[box]]\npose = { xyz_m = [1500, 0, 0] }\nhalf_extents_m = [1, 1, 1]\n", 2, "metres"},
  };
  for (const BadCell& b : cases) {
    WorkCellConfig c;
    c.name = "unchanged";
    const auto r = load_work_cell_string(b.text, "bad.toml", c);
    EXPECT_FALSE(r.ok()) << b.text;
    EXPECT_EQ(r.line, b.line) << r.message();
    EXPECT_NE(r.message().find(b.says), std::string::npos) << r.message();
    EXPECT_EQ(r.message().rfind("bad.toml:", 0), 0u) << r.message();
    EXPECT_EQ(c.name, "unchanged");
  }
  WorkCellConfig c;
  EXPECT_EQ(load_work_cell_file("/nonexistent/cell.toml", c).status,
            ModelLoadStatus::kFileUnreadable);
}

}  // namespace

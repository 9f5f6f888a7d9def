// Robot model loader: the default YuMi model, a compact valid file, and rejections of broken
// files with file:line:col and a sentence.
#include <gtest/gtest.h>

#include <algorithm>

#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>

#include "control/robot_model.hpp"

namespace tcss::control {
namespace {

const std::string kSource = TCSS_SOURCE_DIR;
const std::string kData = kSource + "/tests/data/robot/";

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(RobotModel, GivenDefaultYumiFileWhenLoadedThenItHoldsTheUrdfNumbers) {
  RobotModel model;
  const ModelLoadResult r = load_robot_model_file(kSource + "/" + kDefaultRobotModelPath, model);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(model.name, "abb-irb14000-yumi");
  const ArmModel& left = model.arm(Arm::kLeft);
  const ArmModel& right = model.arm(Arm::kRight);
  EXPECT_EQ(left.name, "left");
  EXPECT_EQ(right.name, "right");
  // Joint 1 origins mirror each other in y (yumi_joint_1_l / _r of the URDF).
  EXPECT_NEAR(left.joints[0].T_parent_joint.translation().y(), 0.0725, 1e-12);
  EXPECT_NEAR(right.joints[0].T_parent_joint.translation().y(), -0.0725, 1e-12);
  // Chain position 3 is ABB's axis 7.
  EXPECT_EQ(left.joints[2].name, "yumi_joint_7_l");
  EXPECT_EQ(right.joints[3].name, "yumi_joint_3_r");
  EXPECT_NEAR(left.joints[1].limits.q_min_rad, -143.5 * std::numbers::pi / 180.0, 1e-9);
  EXPECT_NEAR(left.joints[1].limits.q_max_rad, 43.5 * std::numbers::pi / 180.0, 1e-9);
  EXPECT_NEAR(left.joints[4].limits.qdot_max_radps, 400.0 * std::numbers::pi / 180.0, 1e-9);
  EXPECT_EQ(left.swivel.shoulder, 1);
  EXPECT_EQ(left.swivel.elbow, 3);
  EXPECT_EQ(left.swivel.wrist, 5);
  for (const ArmModel* arm : {&left, &right}) {
    for (const JointModel& j : arm->joints) {
      EXPECT_NEAR(j.axis.norm(), 1.0, 1e-12);
      EXPECT_LT(j.limits.q_min_rad, j.limits.q_max_rad);
      EXPECT_GT(j.limits.qddot_max_radps2, 0.0);
      EXPECT_TRUE(j.T_parent_joint.linear().isUnitary(1e-9));
    }
    for (double radius : arm->link_radius_m)
      EXPECT_GT(radius, 0.0);
  }
}

TEST(RobotModel, GivenUrdfRpyWhenConvertedThenYawPitchRollAboutFixedAxes) {
  // rpy = [0, 0, pi/2]: x goes to y.
  const Mat3 R = rotation_from_rpy(Vec3(0.0, 0.0, std::numbers::pi / 2));
  EXPECT_TRUE((R * Vec3::UnitX()).isApprox(Vec3::UnitY(), 1e-12));
  // Order: roll first (about fixed x), then pitch about fixed y: R = Ry(p) Rx(r).
  const Mat3 R2 = rotation_from_rpy(Vec3(std::numbers::pi / 2, std::numbers::pi / 2, 0.0));
  // Rx(pi/2) takes y to z, then Ry(pi/2) takes z to x.
  EXPECT_TRUE((R2 * Vec3::UnitY()).isApprox(Vec3::UnitX(), 1e-12));
}

TEST(RobotModel, GivenCompactValidFileWhenLoadedFromStringThenOk) {
  RobotModel model;
  const ModelLoadResult r =
      load_robot_model_string(read_text(kData + "valid_compact.toml"), "mem.toml", model);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(model.name, "test");
  EXPECT_NEAR(model.arm(Arm::kRight).T_last_tcp.translation().z(), 0.05, 1e-12);
}

TEST(SpotLayout, GivenASpotTableWhenLoadedThenItsLinkBoardAndPoseAreKept) {
  std::string text = read_text(kData + "valid_compact.toml");
  text +=
      "\n[[arm.spot]]\nlink = 3\nboard = 1\nindex = 4\n"
      "pose = { xyz_m = [0.01, 0.02, 0.03], rpy_rad = [0.0, 0.0, 1.5707963267948966] }\n";
  RobotModel model;
  const ModelLoadResult r = load_robot_model_string(text, "spot.toml", model);
  ASSERT_TRUE(r.ok()) << r.message();
  const ArmModel& arm = model.arm(Arm::kRight);
  ASSERT_EQ(arm.spot_count, 1);
  EXPECT_EQ(arm.spots[0].link, 2);
  EXPECT_EQ(arm.spots[0].board, 1);
  EXPECT_EQ(arm.spots[0].index, 4);
  EXPECT_TRUE(arm.spots[0].T_link_spot.translation().isApprox(Vec3(0.01, 0.02, 0.03)));
  EXPECT_TRUE((arm.spots[0].T_link_spot.linear() * Vec3::UnitX()).isApprox(Vec3::UnitY(), 1e-12));
}

TEST(SpotLayout, GivenASpotWithoutIndexThenRejectedAtItsLine) {
  std::string text = read_text(kData + "valid_compact.toml");
  const auto lines_before = std::count(text.begin(), text.end(), '\n');
  text += "\n[[arm.spot]]\nboard = 1\nlink = 3\n";
  RobotModel model;
  const ModelLoadResult r = load_robot_model_string(text, "spot.toml", model);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.line, static_cast<std::uint32_t>(lines_before + 2)) << r.message();
  EXPECT_NE(r.message().find("has no 'index'"), std::string::npos) << r.message();
}

TEST(SpotLayout, DuplicateSpotsAndBoardsOnBothArmsAreRejected) {
  const std::string base = read_text(kData + "valid_compact.toml");
  const std::string spot =
      "\n[[arm.spot]]\nlink = 3\nboard = 1\nindex = 4\n"
      "pose = { xyz_m = [0.0, 0.0, 0.0], rpy_rad = [0.0, 0.0, 0.0] }\n";
  RobotModel model;
  ModelLoadResult r = load_robot_model_string(base + spot + spot, "dup.toml", model);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("defined twice"), std::string::npos) << r.message();
  EXPECT_GT(r.line, 0u);
}

TEST(SpotLayout, GivenTheDefaultModelThenRingsFollowTable51OnBothArms) {
  RobotModel model;
  const ModelLoadResult r =
      load_robot_model_file(std::string(TCSS_SOURCE_DIR) + "/config/robot/yumi.toml", model);
  ASSERT_TRUE(r.ok()) << r.message();
  for (int a = 0; a < kArms; ++a) {
    const ArmModel& arm = model.arms[static_cast<std::size_t>(a)];
    ASSERT_EQ(arm.spot_count, 24);  // upper arm 8 x 2, forearm 8 x 1
    int upper = 0;
    for (int k = 0; k < arm.spot_count; ++k) {
      const SpotModel& s = arm.spots[static_cast<std::size_t>(k)];
      EXPECT_EQ(s.board, 2 * a + (s.link == 1 ? 0 : 1));
      if (s.link == 1) ++upper;
      // The beam (z) is perpendicular to the link and points away from its axis, and the spot
      // sits on the shell, outside the link's capsule.
      const Vec3 end =
          s.link + 1 < kJoints
              ? arm.joints[static_cast<std::size_t>(s.link) + 1].T_parent_joint.translation()
              : arm.T_last_tcp.translation();
      const Vec3 axis = end.normalized();
      const Vec3 z = s.T_link_spot.linear().col(2);
      const Vec3 p = s.T_link_spot.translation();
      EXPECT_NEAR(z.dot(axis), 0.0, 1e-12);
      const Vec3 radial = p - p.dot(axis) * axis;
      EXPECT_GT(radial.dot(z), 0.0);
      EXPECT_GE(radial.norm(), arm.link_radius_m[static_cast<std::size_t>(s.link)]);
      EXPECT_TRUE((s.T_link_spot.linear().transpose() * s.T_link_spot.linear())
                      .isApprox(Mat3::Identity(), 1e-12));
    }
    EXPECT_EQ(upper, 16);
  }
}

TEST(RobotModel, GivenMissingFileWhenLoadedThenUnreadableAndModelUntouched) {
  RobotModel model;
  model.name = "before";
  const ModelLoadResult r = load_robot_model_file(kData + "no_such_file.toml", model);
  EXPECT_EQ(r.status, ModelLoadStatus::kFileUnreadable);
  EXPECT_NE(r.message().find("no_such_file.toml: cannot open"), std::string::npos) << r.message();
  EXPECT_EQ(model.name, "before");
}

struct Rejection {
  const char* file;
  ModelLoadStatus status;
  std::uint32_t line;
  const char* phrase;  ///< part of the sentence
};

class RobotModelRejection : public ::testing::TestWithParam<Rejection> {};

TEST_P(RobotModelRejection, GivenBrokenFileWhenLoadedThenFileLineAndSentence) {
  const Rejection& c = GetParam();
  RobotModel model;
  model.name = "before";
  const std::string path = kData + c.file;
  const ModelLoadResult r = load_robot_model_file(path, model);
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(r.status, c.status) << r.message();
  EXPECT_EQ(r.line, c.line) << r.message();
  EXPECT_GT(r.column, 0u) << r.message();
  const std::string prefix = path + ":" + std::to_string(c.line) + ":";
  EXPECT_EQ(r.message().rfind(prefix, 0), 0u) << r.message();
  EXPECT_NE(r.sentence.find(c.phrase), std::string::npos) << r.message();
  EXPECT_EQ(model.name, "before");
}

INSTANTIATE_TEST_SUITE_P(
    BrokenFiles, RobotModelRejection,
    ::testing::Values(
        Rejection{"missing_axis.toml", ModelLoadStatus::kInvalid, 13,
                  "arm 'left' joint 3 has no 'axis'"},
        Rejection{"six_joints.toml", ModelLoadStatus::kInvalid, 20,
                  "arm 'right' has 6 [[arm.joint]] entries"},
        Rejection{"min_greater_than_max.toml", ModelLoadStatus::kInvalid, 12,
                  "must be greater than position_min_rad"},
        Rejection{"non_unit_axis.toml", ModelLoadStatus::kInvalid, 30,
                  "arm 'right' joint 5 axis has length 2"},
        Rejection{"negative_radius.toml", ModelLoadStatus::kInvalid, 17,
                  "link_radius_m must not be negative"},
        Rejection{"unknown_key.toml", ModelLoadStatus::kInvalid, 11, "unknown key 'axes'"},
        Rejection{"duplicate_arm.toml", ModelLoadStatus::kInvalid, 21,
                  "arm 'left' is defined twice"},
        Rejection{"bad_swivel.toml", ModelLoadStatus::kInvalid, 9,
                  "'wrist_joint' must be an integer from 1 to 7"},
        Rejection{"syntax_error.toml", ModelLoadStatus::kSyntaxError, 13, "not valid TOML"},
        Rejection{"missing_limit.toml", ModelLoadStatus::kInvalid, 29,
                  "arm 'right' joint 4 has no 'velocity_max_radps'"}),
    [](const ::testing::TestParamInfo<Rejection>& param_info) {
      std::string name = param_info.param.file;
      name = name.substr(0, name.find('.'));
      return name;
    });

TEST(RobotModel, GivenStringModelErrorsWhenLoadedThenSourceNameAndLineInMessage) {
  // GIVEN the valid compact model with the right arm's name changed
  std::string text = read_text(kData + "valid_compact.toml");
  const auto at = text.find("name = \"right\"");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 14, "name = \"middle\"");
  RobotModel model;
  // WHEN loaded from memory
  const ModelLoadResult r = load_robot_model_string(text, "inline.toml", model);
  // THEN the message names the source, line 21 (the name) and what is allowed
  EXPECT_EQ(r.status, ModelLoadStatus::kInvalid);
  EXPECT_EQ(r.message().rfind("inline.toml:21:", 0), 0u) << r.message();
  EXPECT_NE(r.sentence.find("\"left\" or \"right\""), std::string::npos) << r.message();
}

TEST(RobotModel, GivenOffsetsInMillimetresWhenLoadedThenRejectedWithHint) {
  std::string text = read_text(kData + "valid_compact.toml");
  const auto at = text.find("xyz_m = [0.0, 0.0, 0.1]");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 23, "xyz_m = [0.0, 0.0, 100.0]");
  RobotModel model;
  const ModelLoadResult r = load_robot_model_string(text, "mm.toml", model);
  EXPECT_EQ(r.status, ModelLoadStatus::kInvalid);
  EXPECT_EQ(r.line, 11u) << r.message();
  EXPECT_NE(r.sentence.find("not millimetres"), std::string::npos) << r.message();
}

TEST(RobotModel, GivenNonFiniteNumberWhenLoadedThenRejected) {
  std::string text = read_text(kData + "valid_compact.toml");
  const auto at = text.find("position_min_rad = -2.0");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 23, "position_min_rad = -inf");
  RobotModel model;
  const ModelLoadResult r = load_robot_model_string(text, "inf.toml", model);
  EXPECT_EQ(r.status, ModelLoadStatus::kInvalid);
  EXPECT_NE(r.sentence.find("must be finite"), std::string::npos) << r.message();
}

}  // namespace
}  // namespace tcss::control

// tcss-tool fk: forward kinematics of one arm of a robot model.
//   in  {"robot": "<path to toml>", "arm": "left"|"right", "q": [7], "qdot": [7] (optional)}
//   out {"tcp": {"position", "rotation", "euler_xyz"}, "links": [{"r_start", "r_end",
//        "v_start", "v_end", "radius"}], "J_task": 7×7, "x_task": [7], "swivel": rad, ...}
#include <string>

#include "control/kinematics.hpp"
#include "control/robot_model.hpp"
#include "json_input.hpp"
#include "tool_registry.hpp"

namespace tcss::tool {
namespace {

template <typename Derived>
Json vec(const Eigen::MatrixBase<Derived>& v) {
  Json a = Json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i)
    a.push_back(v(i));
  return a;
}

template <typename Derived>
Json rows(const Eigen::MatrixBase<Derived>& m) {
  Json a = Json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r)
    a.push_back(vec(m.row(r).transpose()));
  return a;
}

control::JointVec joints(const Json& in, const char* key) {
  const auto v = numbers(field(in, key), key, control::kJoints);
  control::JointVec q;
  for (int i = 0; i < control::kJoints; ++i)
    q(i) = v[static_cast<std::size_t>(i)];
  return q;
}

void run_fk(const Json& in, Json& out) {
  const Json& robot = field(in, "robot");
  if (!robot.is_string()) throw InputError("robot must be the path of a robot model TOML file");
  const Json& arm_json = field(in, "arm");
  if (!arm_json.is_string()) throw InputError("arm must be \"left\" or \"right\"");
  const std::string arm_name = arm_json.get<std::string>();
  control::Arm arm = control::Arm::kLeft;
  if (arm_name == "right") {
    arm = control::Arm::kRight;
  } else if (arm_name != "left") {
    throw InputError("arm must be \"left\" or \"right\", not \"" + arm_name + "\"");
  }
  const control::JointVec q = joints(in, "q");
  const control::JointVec qdot =
      in.contains("qdot") ? joints(in, "qdot") : control::JointVec::Zero().eval();

  control::RobotModel model;
  const control::ModelLoadResult load =
      control::load_robot_model_file(robot.get<std::string>(), model);
  if (!load.ok()) throw InputError(load.message());

  const control::ArmModel& arm_model = model.arm(arm);
  control::ArmKinematics k;
  const control::KinematicsStatus status = control::compute_arm_kinematics(arm_model, q, qdot, k);
  if (status == control::KinematicsStatus::kNonFiniteInput) {
    throw InputError("q and qdot must be finite");
  }

  bool within_limits = true;
  for (int i = 0; i < control::kJoints; ++i) {
    const auto& lim = arm_model.joints[static_cast<std::size_t>(i)].limits;
    within_limits = within_limits && q(i) >= lim.q_min_rad && q(i) <= lim.q_max_rad;
  }

  Json links = Json::array();
  for (const control::LinkSegment& l : k.links) {
    links.push_back(Json{{"r_start", vec(l.r_start_m)},
                         {"r_end", vec(l.r_end_m)},
                         {"v_start", vec(l.v_start_mps)},
                         {"v_end", vec(l.v_end_mps)},
                         {"radius", l.radius_m}});
  }
  out = Json{{"robot", model.name},
             {"arm", arm_name},
             {"tcp",
              {{"position", vec(k.T_world_tcp.translation())},
               {"rotation", rows(k.T_world_tcp.linear())},
               {"euler_xyz", vec(k.x_task.segment<3>(3))}}},
             {"links", links},
             {"x_task", vec(k.x_task)},
             {"J_task", rows(k.J_task)},
             {"swivel", k.x_task(6)},
             {"swivel_degenerate", status == control::KinematicsStatus::kSwivelDegenerate},
             {"shoulder", vec(k.r_shoulder_m)},
             {"elbow", vec(k.r_elbow_m)},
             {"wrist", vec(k.r_wrist_m)},
             {"q_within_limits", within_limits}};
}

const bool registered = register_command(
    "fk", "forward kinematics, link segments, task Jacobian and swivel of one arm", &run_fk);

}  // namespace
}  // namespace tcss::tool

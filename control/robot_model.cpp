// Robot model loader (init time only): TOML via toml++, every error with file:line:col and a
// sentence that says what to change. Format: docs/robot-model.md.
#include "control/robot_model.hpp"

#include <toml++/toml.h>
#include <cmath>
#include <fstream>
#include <initializer_list>
#include <new>
#include <optional>
#include <sstream>
#include <utility>

namespace tcss::control {

Mat3 rotation_from_rpy(const Vec3& rpy_rad) noexcept {
  // URDF: roll about x, then pitch about y, then yaw about z, all about the fixed axes.
  return (Eigen::AngleAxisd(rpy_rad.z(), Vec3::UnitZ()) *
          Eigen::AngleAxisd(rpy_rad.y(), Vec3::UnitY()) *
          Eigen::AngleAxisd(rpy_rad.x(), Vec3::UnitX()))
      .toRotationMatrix();
}

std::string ModelLoadResult::message() const {
  if (ok()) return {};
  std::string out = file;
  if (line > 0) {
    out += ":" + std::to_string(line);
    if (column > 0) out += ":" + std::to_string(column);
  }
  out += ": " + sentence;
  return out;
}

namespace {

constexpr double kAxisUnitTolerance = 1e-4;  ///< | |axis| - 1 | accepted (then normalised)
constexpr double kMaxOffsetMetres = 5.0;     ///< larger offsets are almost surely millimetres
constexpr double kMaxRadiusMetres = 0.5;

/// Internal: carries the location and sentence of the first error to the entry point.
struct Failure {
  std::uint32_t line = 0;
  std::uint32_t column = 0;
  std::string sentence;
};

[[noreturn]] void fail(const toml::source_region& where, std::string sentence) {
  throw Failure{where.begin.line, where.begin.column, std::move(sentence)};
}

std::string join_keys(std::initializer_list<const char*> keys) {
  std::string out;
  for (const char* k : keys) {
    if (!out.empty()) out += ", ";
    out += k;
  }
  return out;
}

/// Every key of `table` must be in `allowed`.
void check_keys(const toml::table& table, std::initializer_list<const char*> allowed,
                const std::string& what) {
  for (auto&& [key, node] : table) {
    bool known = false;
    for (const char* k : allowed)
      known = known || key.str() == k;
    if (!known) {
      fail(key.source(), "unknown key '" + std::string(key.str()) + "' in " + what +
                             "; the keys allowed there are: " + join_keys(allowed));
    }
  }
}

const toml::node& require(const toml::table& table, const char* key, const std::string& what,
                          const char* hint) {
  const toml::node* node = table.get(key);
  if (node == nullptr) {
    fail(table.source(), what + " has no '" + key + "'; add " + key + " = " + hint);
  }
  return *node;
}

/// Like require(), for keys written as table headers: "add <hint>".
const toml::node& require_section(const toml::table& table, const char* key,
                                  const std::string& what, const char* hint) {
  const toml::node* node = table.get(key);
  if (node == nullptr) fail(table.source(), what + " has no '" + key + "'; add " + hint);
  return *node;
}

double finite_number(const toml::node& node, const std::string& what) {
  double x = 0.0;
  if (const auto* f = node.as_floating_point()) {
    x = f->get();
  } else if (const auto* i = node.as_integer()) {
    x = static_cast<double>(i->get());
  } else {
    fail(node.source(), what + " must be a number");
  }
  if (!std::isfinite(x)) fail(node.source(), what + " must be finite, not " + std::to_string(x));
  return x;
}

double number_key(const toml::table& table, const char* key, const std::string& what,
                  const char* hint) {
  return finite_number(require(table, key, what, hint), what + " '" + key + "'");
}

Vec3 vec3(const toml::node& node, const std::string& what) {
  const toml::array* arr = node.as_array();
  if (arr == nullptr || arr->size() != 3) {
    fail(node.source(), what + " must be an array of 3 numbers [x, y, z]");
  }
  Vec3 v;
  for (std::size_t i = 0; i < 3; ++i) {
    v[static_cast<Eigen::Index>(i)] =
        finite_number(*arr->get(i), what + "[" + std::to_string(i) + "]");
  }
  return v;
}

const toml::table& table_of(const toml::node& node, const std::string& what) {
  const toml::table* t = node.as_table();
  if (t == nullptr) fail(node.source(), what + " must be a table");
  return *t;
}

/// A pose { xyz_m = [..], rpy_rad = [..] } (URDF origin convention).
Eigen::Isometry3d pose(const toml::node& node, const std::string& what) {
  const toml::table& t = table_of(node, what + " (a table { xyz_m = [..], rpy_rad = [..] })");
  check_keys(t, {"xyz_m", "rpy_rad"}, what);
  const toml::node& xyz_node = require(t, "xyz_m", what, "[x, y, z] (metres)");
  const Vec3 xyz = vec3(xyz_node, what + " xyz_m");
  if (xyz.cwiseAbs().maxCoeff() > kMaxOffsetMetres) {
    fail(xyz_node.source(), what + " xyz_m has an offset above " +
                                std::to_string(static_cast<int>(kMaxOffsetMetres)) +
                                " m; offsets are in metres, not millimetres");
  }
  const Vec3 rpy =
      vec3(require(t, "rpy_rad", what, "[roll, pitch, yaw] (radians)"), what + " rpy_rad");
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = rotation_from_rpy(rpy);
  T.translation() = xyz;
  return T;
}

std::string string_key(const toml::table& table, const char* key, const std::string& what,
                       const char* hint) {
  const toml::node& node = require(table, key, what, hint);
  const auto* s = node.as_string();
  if (s == nullptr) fail(node.source(), what + " '" + key + "' must be a string");
  return s->get();
}

JointModel parse_joint(const toml::table& t, const std::string& what, double& radius_m) {
  check_keys(t,
             {"name", "origin", "axis", "position_min_rad", "position_max_rad",
              "velocity_max_radps", "acceleration_max_radps2", "link_radius_m"},
             what);
  JointModel j;
  j.name = string_key(t, "name", what, "\"joint name\"");
  j.T_parent_joint = pose(require(t, "origin", what, "{ xyz_m = [x, y, z], rpy_rad = [r, p, y] }"),
                          what + " origin");

  const toml::node& axis_node = require(t, "axis", what, "[x, y, z] (a unit vector)");
  const Vec3 axis = vec3(axis_node, what + " axis");
  const double norm = axis.norm();
  if (std::abs(norm - 1.0) > kAxisUnitTolerance) {
    std::ostringstream s;
    s << what << " axis has length " << norm << "; give a unit vector (length 1 within "
      << kAxisUnitTolerance << ")";
    fail(axis_node.source(), s.str());
  }
  j.axis = axis / norm;

  j.limits.q_min_rad = number_key(t, "position_min_rad", what, "<radians>");
  const toml::node& max_node = require(t, "position_max_rad", what, "<radians>");
  j.limits.q_max_rad = finite_number(max_node, what + " 'position_max_rad'");
  if (!(j.limits.q_min_rad < j.limits.q_max_rad)) {
    std::ostringstream s;
    s << what << " position_max_rad (" << j.limits.q_max_rad
      << ") must be greater than position_min_rad (" << j.limits.q_min_rad << ")";
    fail(max_node.source(), s.str());
  }

  const toml::node& v_node = require(t, "velocity_max_radps", what, "<rad/s, positive>");
  j.limits.qdot_max_radps = finite_number(v_node, what + " 'velocity_max_radps'");
  if (!(j.limits.qdot_max_radps > 0.0)) {
    fail(v_node.source(), what + " velocity_max_radps must be positive");
  }
  const toml::node& a_node = require(t, "acceleration_max_radps2", what, "<rad/s^2, positive>");
  j.limits.qddot_max_radps2 = finite_number(a_node, what + " 'acceleration_max_radps2'");
  if (!(j.limits.qddot_max_radps2 > 0.0)) {
    fail(a_node.source(), what + " acceleration_max_radps2 must be positive");
  }

  const toml::node& r_node = require(t, "link_radius_m", what, "<metres, >= 0>");
  radius_m = finite_number(r_node, what + " 'link_radius_m'");
  if (radius_m < 0.0) fail(r_node.source(), what + " link_radius_m must not be negative");
  if (radius_m > kMaxRadiusMetres) {
    fail(r_node.source(), what + " link_radius_m is above 0.5 m; radii are in metres");
  }
  return j;
}

int swivel_joint(const toml::table& t, const char* key, const std::string& what) {
  const toml::node& node = require(t, key, what, "<joint position 1..7>");
  const auto* i = node.as_integer();
  if (i == nullptr || i->get() < 1 || i->get() > kJoints) {
    fail(node.source(), what + " '" + key + "' must be an integer from 1 to 7");
  }
  return static_cast<int>(i->get()) - 1;
}

SwivelPoints parse_swivel(const toml::table& t, const std::string& what) {
  check_keys(t, {"shoulder_joint", "elbow_joint", "wrist_joint"}, what);
  SwivelPoints s;
  s.shoulder = swivel_joint(t, "shoulder_joint", what);
  s.elbow = swivel_joint(t, "elbow_joint", what);
  s.wrist = swivel_joint(t, "wrist_joint", what);
  if (!(s.shoulder < s.elbow && s.elbow < s.wrist)) {
    fail(t.source(), what + " needs shoulder_joint < elbow_joint < wrist_joint along the chain");
  }
  return s;
}

// Every (board, spot) pair is wired once, and each board sits on one arm's shell.
struct SpotWiring {
  std::array<int, 32> board_arm;
  std::array<std::array<bool, 16>, 32> used{};
  SpotWiring() { board_arm.fill(-1); }
};

int integer_key(const toml::table& t, const char* key, const std::string& what, int lo, int hi) {
  const toml::node& node = require(t, key, what, "<integer>");
  const auto* i = node.as_integer();
  if (i == nullptr || i->get() < lo || i->get() > hi) {
    fail(node.source(), what + " '" + key + "' must be an integer from " + std::to_string(lo) +
                            " to " + std::to_string(hi));
  }
  return static_cast<int>(i->get());
}

void add_spot(ArmModel& arm, int arm_index, SpotWiring& wiring, const SpotModel& spot,
              const toml::node& where, const std::string& what) {
  int& owner = wiring.board_arm[static_cast<std::size_t>(spot.board)];
  if (owner >= 0 && owner != arm_index) {
    fail(where.source(), what + ": sensor board " + std::to_string(spot.board) +
                             " already has spots on the other arm; a board sits on one arm");
  }
  owner = arm_index;
  bool& u = wiring.used[static_cast<std::size_t>(spot.board)][static_cast<std::size_t>(spot.index)];
  if (u) {
    fail(where.source(), what + ": spot " + std::to_string(spot.index) + " of sensor board " +
                             std::to_string(spot.board) +
                             " is defined twice; give every spot its own board and index");
  }
  u = true;
  if (arm.spot_count == kMaxSpotsPerArm) {
    fail(where.source(),
         what + " gives the arm more than " + std::to_string(kMaxSpotsPerArm) + " spots");
  }
  arm.spots[static_cast<std::size_t>(arm.spot_count++)] = spot;
}

/// The vector from link i's frame origin to its end (the next joint's origin, or the TCP).
Vec3 link_end_in_link_frame(const ArmModel& arm, int link) {
  return link + 1 < kJoints
             ? arm.joints[static_cast<std::size_t>(link) + 1].T_parent_joint.translation()
             : arm.T_last_tcp.translation();
}

// [[arm.spot]]: one spot, its pose on a link given directly.
void parse_spot(const toml::table& t, const std::string& what, ArmModel& arm, int arm_index,
                SpotWiring& wiring) {
  check_keys(t, {"link", "board", "index", "pose"}, what);
  SpotModel s;
  s.link = integer_key(t, "link", what, 1, kLinks) - 1;
  s.board = integer_key(t, "board", what, 0, 31);
  s.index = integer_key(t, "index", what, 0, 15);
  s.T_link_spot =
      pose(require(t, "pose", what, "{ xyz_m = [x, y, z], rpy_rad = [r, p, y] }"), what + " pose");
  add_spot(arm, arm_index, wiring, s, t, what);
}

// [[arm.ring]]: a ring of equally spaced spots around a link, as the sizing rule of eq. (5.21)
// lays them out; each spot looks radially outward.
void parse_ring(const toml::table& t, const std::string& what, ArmModel& arm, int arm_index,
                SpotWiring& wiring) {
  check_keys(t, {"link", "board", "first_index", "count", "at", "radius_m", "phase_rad"}, what);
  const int link = integer_key(t, "link", what, 1, kLinks) - 1;
  const int board = integer_key(t, "board", what, 0, 31);
  const int first = integer_key(t, "first_index", what, 0, 15);
  const int count = integer_key(t, "count", what, 1, 16);
  if (first + count > 16) {
    fail(t.source(), what + " uses spot numbers " + std::to_string(first) + ".." +
                         std::to_string(first + count - 1) + "; a board has spots 0..15");
  }
  const toml::node& at_node = require(t, "at", what, "<0..1, fraction along the link>");
  const double at = finite_number(at_node, what + " 'at'");
  if (at < 0.0 || at > 1.0) fail(at_node.source(), what + " 'at' must be between 0 and 1");
  const toml::node& r_node = require(t, "radius_m", what, "<metres, the shell radius>");
  const double radius = finite_number(r_node, what + " 'radius_m'");
  if (!(radius > 0.0) || radius > kMaxRadiusMetres) {
    fail(r_node.source(), what + " radius_m must be positive and at most 0.5 m");
  }
  const double phase = number_key(t, "phase_rad", what, "<radians>");
  const Vec3 end = link_end_in_link_frame(arm, link);
  if (end.norm() < 1e-3) {
    fail(t.source(), what + ": link " + std::to_string(link + 1) +
                         " is shorter than 1 mm, so a ring has no axis; use another link or "
                         "[[arm.spot]] entries");
  }
  const Vec3 axis = end.normalized();
  const Vec3 u = axis.unitOrthogonal();
  const Vec3 v = axis.cross(u);
  for (int k = 0; k < count; ++k) {
    const double phi = phase + 2.0 * 3.14159265358979323846 * k / count;
    const Vec3 beam = std::cos(phi) * u + std::sin(phi) * v;
    SpotModel s;
    s.link = link;
    s.board = board;
    s.index = first + k;
    Mat3 R;
    R.col(2) = beam;  // the beam is the spot's z axis (eq. 5.22)
    R.col(0) = axis;
    R.col(1) = beam.cross(axis);
    s.T_link_spot.linear() = R;
    s.T_link_spot.translation() = at * end + radius * beam;
    add_spot(arm, arm_index, wiring, s, t, what);
  }
}

void parse_arm(const toml::table& t, const std::string& what, ArmModel& arm, int arm_index,
               SpotWiring& wiring) {
  check_keys(t, {"name", "base", "tcp", "swivel", "joint", "spot", "ring"}, what);
  arm.T_world_base = pose(require(t, "base", what, "{ xyz_m = [x, y, z], rpy_rad = [r, p, y] }"),
                          "arm '" + arm.name + "' base");
  arm.T_last_tcp = pose(require(t, "tcp", what, "{ xyz_m = [x, y, z], rpy_rad = [r, p, y] }"),
                        "arm '" + arm.name + "' tcp");
  arm.swivel = parse_swivel(
      table_of(
          require(t, "swivel", what, "{ shoulder_joint = 2, elbow_joint = 4, wrist_joint = 6 }"),
          "arm '" + arm.name + "' swivel"),
      "arm '" + arm.name + "' swivel");

  const toml::node& joints_node = require_section(t, "joint", what, "seven [[arm.joint]] tables");
  const toml::array* joints = joints_node.as_array();
  if (joints == nullptr || !joints->is_array_of_tables()) {
    fail(joints_node.source(), what + " 'joint' must be [[arm.joint]] tables");
  }
  if (joints->size() != static_cast<std::size_t>(kJoints)) {
    fail(t.source(), "arm '" + arm.name + "' has " + std::to_string(joints->size()) +
                         " [[arm.joint]] entries; a tcss arm has exactly 7 revolute joints");
  }
  for (std::size_t i = 0; i < joints->size(); ++i) {
    const std::string jwhat = "arm '" + arm.name + "' joint " + std::to_string(i + 1);
    arm.joints[i] = parse_joint(*joints->get(i)->as_table(), jwhat, arm.link_radius_m[i]);
  }

  // The sensor spot layout: [[arm.ring]] rings and [[arm.spot]] single spots, in file order.
  arm.spot_count = 0;
  for (const char* key : {"ring", "spot"}) {
    const toml::node* node = t.get(key);
    if (node == nullptr) continue;
    const toml::array* arr = node->as_array();
    if (arr == nullptr || !arr->is_array_of_tables()) {
      fail(node->source(), what + " '" + key + "' must be [[arm." + key + "]] tables");
    }
    for (std::size_t i = 0; i < arr->size(); ++i) {
      const std::string swhat = "arm '" + arm.name + "' " + key + " " + std::to_string(i + 1);
      if (key[0] == 'r') {
        parse_ring(*arr->get(i)->as_table(), swhat, arm, arm_index, wiring);
      } else {
        parse_spot(*arr->get(i)->as_table(), swhat, arm, arm_index, wiring);
      }
    }
  }
}

void parse_root(const toml::table& root, RobotModel& model) {
  check_keys(root, {"robot", "arm"}, "the top level");
  const toml::node& robot_node =
      require_section(root, "robot", "the file", "a [robot] table with name = \"...\"");
  const toml::table& robot = table_of(robot_node, "[robot]");
  check_keys(robot, {"name"}, "[robot]");
  model.name = string_key(robot, "name", "[robot]", "\"model name\"");

  const toml::node& arms_node =
      require_section(root, "arm", "the file", "two [[arm]] tables, \"left\" and \"right\"");
  const toml::array* arms = arms_node.as_array();
  if (arms == nullptr || !arms->is_array_of_tables()) {
    fail(arms_node.source(), "'arm' must be [[arm]] tables");
  }
  if (arms->size() != static_cast<std::size_t>(kArms)) {
    fail(arms_node.source(), "the file has " + std::to_string(arms->size()) +
                                 " [[arm]] table(s); a tcss robot has exactly two, named "
                                 "\"left\" and \"right\"");
  }
  std::array<bool, kArms> seen{};
  SpotWiring wiring;
  for (std::size_t i = 0; i < arms->size(); ++i) {
    const toml::table& t = *arms->get(i)->as_table();
    const std::string what = "[[arm]] number " + std::to_string(i + 1);
    const toml::node& name_node = require(t, "name", what, "\"left\" or \"right\"");
    const auto* name = name_node.as_string();
    std::size_t index = 0;
    if (name != nullptr && name->get() == "left") {
      index = static_cast<std::size_t>(Arm::kLeft);
    } else if (name != nullptr && name->get() == "right") {
      index = static_cast<std::size_t>(Arm::kRight);
    } else {
      fail(name_node.source(), what + " name must be \"left\" or \"right\"");
    }
    if (seen[index]) {
      fail(name_node.source(), "arm '" + name->get() +
                                   "' is defined twice; define \"left\" "
                                   "and \"right\" once each");
    }
    seen[index] = true;
    ArmModel& arm = model.arms[index];
    arm.name = name->get();
    parse_arm(t, "arm '" + arm.name + "'", arm, static_cast<int>(index), wiring);
  }
}

ModelLoadResult parse_text(std::string_view text, const std::string& source_name, RobotModel& out) {
  ModelLoadResult result;
  result.file = source_name;
  try {
    toml::table root;
    try {
      root = toml::parse(text, std::string_view(source_name));
    } catch (const toml::parse_error& e) {
      result.status = ModelLoadStatus::kSyntaxError;
      result.line = e.source().begin.line;
      result.column = e.source().begin.column;
      result.sentence = "not valid TOML: " + std::string(e.description());
      return result;
    }
    RobotModel model;
    parse_root(root, model);
    out = std::move(model);
  } catch (const Failure& f) {
    result.status = ModelLoadStatus::kInvalid;
    result.line = f.line;
    result.column = f.column;
    result.sentence = f.sentence;
  } catch (const std::bad_alloc&) {
    result.status = ModelLoadStatus::kInvalid;
    result.sentence = "out of memory while reading the robot model";
  }
  return result;
}

}  // namespace

ModelLoadResult load_robot_model_string(std::string_view toml_text, const std::string& source_name,
                                        RobotModel& out) {
  try {
    return parse_text(toml_text, source_name, out);
  } catch (...) {
    ModelLoadResult r;
    r.status = ModelLoadStatus::kInvalid;
    r.file = source_name;
    r.sentence = "unexpected failure while reading the robot model";
    return r;
  }
}

ModelLoadResult load_robot_model_file(const std::string& path, RobotModel& out) {
  try {
    std::ifstream in(path, std::ios::binary);
    if (!in) {
      ModelLoadResult r;
      r.status = ModelLoadStatus::kFileUnreadable;
      r.file = path;
      r.sentence = "cannot open the robot model file; check the path";
      return r;
    }
    std::ostringstream text;
    text << in.rdbuf();
    if (in.bad()) {
      ModelLoadResult r;
      r.status = ModelLoadStatus::kFileUnreadable;
      r.file = path;
      r.sentence = "cannot read the robot model file";
      return r;
    }
    return parse_text(text.str(), path, out);
  } catch (...) {
    ModelLoadResult r;
    r.status = ModelLoadStatus::kFileUnreadable;
    r.file = path;
    r.sentence = "unexpected failure while reading the robot model file";
    return r;
  }
}

}  // namespace tcss::control

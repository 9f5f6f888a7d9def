// Work-cell loader (init time only): TOML via toml++, errors with file:line:col and a sentence.
// Format: docs/work-cell.md.
#include "control/work_cell.hpp"

#include <toml++/toml.h>

#include <cmath>
#include <initializer_list>
#include <utility>

#include "control/toml_fields.hpp"

namespace tcss::control {
namespace {

using toml_fields::check_keys;
using toml_fields::fail;
using toml_fields::number;

const toml::node& require(const toml::table& t, const char* key, const std::string& what,
                          const char* hint) {
  const toml::node* n = t.get(key);
  if (n == nullptr) fail(t.source(), what + " has no '" + key + "'; add " + key + " = " + hint);
  return *n;
}

template <int N>
Eigen::Matrix<double, N, 1> vec(const toml::node& n, const std::string& what) {
  const toml::array* a = n.as_array();
  if (a == nullptr || a->size() != N) {
    fail(n.source(), what + " must be an array of " + std::to_string(N) + " numbers");
  }
  Eigen::Matrix<double, N, 1> v;
  for (int i = 0; i < N; ++i)
    v[i] = number(*a->get(static_cast<std::size_t>(i)), what + "[" + std::to_string(i) + "]");
  return v;
}

/// A pose { xyz_m = [..], rpy_rad = [..] } (URDF convention, docs/robot-model.md).
Eigen::Isometry3d pose(const toml::node& n, const std::string& what) {
  const toml::table* t = n.as_table();
  if (t == nullptr) fail(n.source(), what + " must be a table { xyz_m = [..], rpy_rad = [..] }");
  check_keys(*t, {"xyz_m", "rpy_rad"}, what);
  const toml::node& xyz_node = require(*t, "xyz_m", what, "[x, y, z] (metres)");
  const Vec3 xyz = vec<3>(xyz_node, what + " xyz_m");
  if (xyz.cwiseAbs().maxCoeff() > 20.0) {
    fail(xyz_node.source(), what + " xyz_m is over 20 m from the origin; positions are in metres");
  }
  Vec3 rpy = Vec3::Zero();
  if (const toml::node* r = t->get("rpy_rad")) rpy = vec<3>(*r, what + " rpy_rad");
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = rotation_from_rpy(rpy);
  T.translation() = xyz;
  return T;
}

double positive(const toml::table& t, const char* key, const std::string& what, const char* hint) {
  const toml::node& n = require(t, key, what, hint);
  const double x = number(n, what + " '" + key + "'");
  if (!(x > 0.0)) fail(n.source(), what + " " + key + " must be positive");
  if (x > 20.0) fail(n.source(), what + " " + key + " is over 20 m; sizes are in metres");
  return x;
}

void add_box(WorkCellConfig& c, const toml::node& where, const std::string& name,
             const FixtureBox& box) {
  if (c.cell.box_count == kMaxFixtures) {
    fail(where.source(),
         "more than " + std::to_string(kMaxFixtures) + " fixtures; merge some into larger boxes");
  }
  c.fixture_names[static_cast<std::size_t>(c.cell.box_count)] = name;
  c.cell.boxes[static_cast<std::size_t>(c.cell.box_count++)] = box;
}

std::string name_of(const toml::table& t, const std::string& fallback) {
  if (const toml::node* n = t.get("name")) {
    if (const auto* s = n->as_string()) return s->get();
    fail(n->source(), fallback + " name must be a string");
  }
  return fallback;
}

void parse_root(const toml::table& root, WorkCellConfig& c) {
  check_keys(root, {"name", "filter_tolerance_m", "robot_base", "table", "box"}, "the work cell");
  c.name = name_of(root, "cell");
  if (const toml::node* n = root.get("filter_tolerance_m")) {
    c.filter_tolerance_m = number(*n, "filter_tolerance_m");
    if (!(c.filter_tolerance_m >= 0.0 && c.filter_tolerance_m <= 0.2)) {
      fail(n->source(), "filter_tolerance_m must be between 0 and 0.2 m (default 0.03)");
    }
  }
  if (const toml::node* n = root.get("robot_base")) c.T_world_robot = pose(*n, "robot_base");
  for (const char* kind : {"table", "box"}) {
    const toml::node* n = root.get(kind);
    if (n == nullptr) continue;
    const toml::array* arr = n->as_array();
    if (arr == nullptr || !arr->is_array_of_tables()) {
      fail(n->source(), std::string("'") + kind + "' must be written as [[" + kind + "]] tables");
    }
    for (std::size_t i = 0; i < arr->size(); ++i) {
      const toml::table& t = *arr->get(i)->as_table();
      const std::string what = std::string("[[") + kind + "]] number " + std::to_string(i + 1);
      FixtureBox box;
      if (std::string(kind) == "table") {
        // A table top: its upper surface's centre, its size in x and y and its thickness,
        // turned by yaw about the vertical.
        check_keys(t, {"name", "top_center_m", "size_m", "thickness_m", "yaw_rad"}, what);
        const Vec3 top =
            vec<3>(require(t, "top_center_m", what, "[x, y, z] (metres)"), what + " top_center_m");
        const toml::node& size_node = require(t, "size_m", what, "[length x, width y] (metres)");
        const Eigen::Vector2d size = vec<2>(size_node, what + " size_m");
        if (!(size.minCoeff() > 0.0)) fail(size_node.source(), what + " size_m must be positive");
        const double thick = positive(t, "thickness_m", what, "<metres>");
        double yaw = 0.0;
        if (const toml::node* y = t.get("yaw_rad")) yaw = number(*y, what + " yaw_rad");
        box.T_world_box.linear() = rotation_from_rpy(Vec3(0.0, 0.0, yaw));
        box.T_world_box.translation() = top - Vec3(0.0, 0.0, thick / 2.0);
        box.half_extents_m = Vec3(size.x() / 2.0, size.y() / 2.0, thick / 2.0);
      } else {
        check_keys(t, {"name", "pose", "half_extents_m"}, what);
        box.T_world_box = pose(
            require(t, "pose", what, "{ xyz_m = [x, y, z], rpy_rad = [r, p, y] }"), what + " pose");
        const toml::node& h = require(t, "half_extents_m", what, "[hx, hy, hz] (metres)");
        box.half_extents_m = vec<3>(h, what + " half_extents_m");
        if (!(box.half_extents_m.minCoeff() > 0.0)) {
          fail(h.source(), what + " half_extents_m must all be positive (half the box's size)");
        }
      }
      add_box(c, *arr->get(i), name_of(t, std::string(kind) + std::to_string(i + 1)), box);
    }
  }
}

ModelLoadResult parse_text(std::string_view text, const std::string& source, WorkCellConfig& out) {
  ModelLoadResult r;
  r.file = source;
  try {
    toml::table root;
    try {
      root = toml::parse(text, std::string_view(source));
    } catch (const toml::parse_error& e) {
      r.status = ModelLoadStatus::kSyntaxError;
      r.line = e.source().begin.line;
      r.column = e.source().begin.column;
      r.sentence = "not valid TOML: " + std::string(e.description());
      return r;
    }
    WorkCellConfig c;
    parse_root(root, c);
    out = std::move(c);
  } catch (const toml_fields::FieldError& f) {
    toml_fields::to_result(f, r);
  } catch (...) {
    r.status = ModelLoadStatus::kInvalid;
    r.sentence = "unexpected failure while reading the work cell";
  }
  return r;
}

}  // namespace

ModelLoadResult load_work_cell_string(std::string_view toml_text, const std::string& source_name,
                                      WorkCellConfig& out) {
  return parse_text(toml_text, source_name, out);
}

ModelLoadResult load_work_cell_file(const std::string& path, WorkCellConfig& out) {
  ModelLoadResult r;
  std::string text;
  if (!toml_fields::read_file(path, "work-cell file", text, r)) return r;
  return parse_text(text, path, out);
}

void apply_robot_base(const Eigen::Isometry3d& T_world_robot, RobotModel& model) noexcept {
  for (auto& arm : model.arms)
    arm.T_world_base = T_world_robot * arm.T_world_base;
}

}  // namespace tcss::control

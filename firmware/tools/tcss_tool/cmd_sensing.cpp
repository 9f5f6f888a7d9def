// tcss-tool sizing (eq. 5.21) and reconstruct (eqs. 5.22-5.23).
#include <Eigen/Core>
#include <Eigen/LU>

#include "control/sensor_geometry.hpp"
#include "json_input.hpp"

namespace tcss::tool {
namespace {

void run_sizing(const Json& in, Json& out) {
  control::SizingInput s;
  s.w_obj_m = number(field(in, "w_obj_m"), "w_obj_m");
  s.l_obj_m = number(field(in, "l_obj_m"), "l_obj_m");
  s.d_o_m = number(field(in, "d_o_m"), "d_o_m");
  s.d_s_m = number(field(in, "d_s_m"), "d_s_m");
  s.l_s_m = number(field(in, "l_s_m"), "l_s_m");
  s.n_pC = number(field(in, "n_pC"), "n_pC");
  s.n_pL = number(field(in, "n_pL"), "n_pL");
  control::SizingResult r;
  if (control::size_sensor_shell(s, r) != control::SizingStatus::kOk) {
    throw InputError("sizes and point counts must be positive and d_o_m must not be negative");
  }
  out = {{"n_sc", r.n_sc},
         {"n_sl", r.n_sl},
         {"n_sc_exact", r.n_sc_exact},
         {"n_sl_exact", r.n_sl_exact}};
}

Eigen::Matrix4d transform(const Json& in, const std::string& key) {
  const auto m = matrix(field(in, key), key, 4, 4);
  Eigen::Matrix4d T;
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j)
      T(i, j) = m[i][j];
  }
  const Eigen::Vector4d last = T.row(3).transpose();
  if ((last - Eigen::Vector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-9) {
    throw InputError(key + " must be homogeneous: its last row must be [0, 0, 0, 1]");
  }
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  if ((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-6 ||
      R.determinant() < 0) {
    throw InputError(key + " must have a rotation (orthonormal, determinant +1) as its 3x3 block");
  }
  return T;
}

void run_reconstruct(const Json& in, Json& out) {
  const Eigen::Matrix4d Twr = transform(in, "T_world_robot");
  const Eigen::Matrix4d Trl = transform(in, "T_robot_link");
  const Eigen::Matrix4d Tls = transform(in, "T_link_spot");
  const double d = number(field(in, "d_m"), "d_m");
  if (d < 0) throw InputError("d_m must not be negative");
  const Eigen::Vector3d r = control::reconstruct_obstacle(Twr, Trl, Tls, d);
  out = {{"r_o", {r.x(), r.y(), r.z()}}};
}

const bool kRegistered =
    register_command("sizing", "spots per ring and rings of a sensor shell, eq. (5.21)",
                     &run_sizing) &&
    register_command("reconstruct", "obstacle position from a spot reading, eqs. (5.22)-(5.23)",
                     &run_reconstruct);

}  // namespace
}  // namespace tcss::tool

#include "control/sensor_geometry.hpp"

#include <cmath>

namespace tcss::control {
namespace {

bool positive(double x) noexcept {
  return std::isfinite(x) && x > 0.0;
}

std::int32_t round_up(double x) noexcept {
  const double r = std::round(x);
  if (std::fabs(x - r) < 1e-9) return static_cast<std::int32_t>(r);
  return static_cast<std::int32_t>(std::ceil(x));
}

}  // namespace

SizingStatus size_sensor_shell(const SizingInput& in, SizingResult& out) noexcept {
  if (!positive(in.w_obj_m) || !positive(in.l_obj_m) || !positive(in.d_s_m) ||
      !positive(in.l_s_m) || !positive(in.n_pC) || !positive(in.n_pL) || !std::isfinite(in.d_o_m) ||
      in.d_o_m < 0.0) {
    return SizingStatus::kInvalidInput;
  }
  constexpr double kPi = 3.14159265358979323846;
  // eq. (5.21), first line: the angular spacing δα that puts n_pC spots on an object of width
  // w_obj at distance d_o from a shell of diameter d_s, and n_sc = 2π/δα.
  const double half_angle = std::atan(in.w_obj_m / (2.0 * (in.d_s_m / 2.0 + in.d_o_m)));
  out.n_sc_exact = kPi * in.n_pC / half_angle;
  // eq. (5.21), second line: δl = l_obj / n_pL, n_sl = l_s/δl + 1.
  out.n_sl_exact = in.l_s_m / in.l_obj_m * in.n_pL + 1.0;
  out.n_sc = round_up(out.n_sc_exact);
  out.n_sl = round_up(out.n_sl_exact);
  return SizingStatus::kOk;
}

Eigen::Vector3d reconstruct_obstacle(const Eigen::Matrix4d& T_world_robot,
                                     const Eigen::Matrix4d& T_robot_link,
                                     const Eigen::Matrix4d& T_link_spot, double d_m) noexcept {
  const Eigen::Vector4d p_k(0.0, 0.0, d_m, 1.0);                                   // eq. (5.22)
  const Eigen::Vector4d r = T_world_robot * (T_robot_link * (T_link_spot * p_k));  // eq. (5.23)
  return r.head<3>();
}

}  // namespace tcss::control

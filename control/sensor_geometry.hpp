// Sensor geometry of the distributed distance sensor (thesis, section 5.3.2): the sizing rule
// of eq. (5.21) and the reconstruction of a detected obstacle's position, eqs. (5.22)–(5.23).
// Pure functions; no allocation.
#pragma once

#include <Eigen/Core>
#include <cstdint>

namespace tcss::control {

struct SizingInput {
  double w_obj_m = 0;  ///< w_obj: width of the smallest object to detect
  double l_obj_m = 0;  ///< l_obj: its length (along the shell axis)
  double d_o_m = 0;    ///< d_o: its distance from the shell surface
  double d_s_m = 0;    ///< d_s: shell diameter
  double l_s_m = 0;    ///< l_s: shell length
  double n_pC = 1;     ///< points to detect on the object around the shell (circular)
  double n_pL = 1;     ///< points to detect on the object along the shell (longitudinal)
};

struct SizingResult {
  std::int32_t n_sc = 0;  ///< spots per ring
  std::int32_t n_sl = 0;  ///< rings on the shell
  double n_sc_exact = 0;  ///< the unrounded values of eq. (5.21)
  double n_sl_exact = 0;
};

enum class SizingStatus : std::uint8_t { kOk, kInvalidInput };

/// eq. (5.21): n_sc = π n_pC / atan(w_obj / (2 (d_s/2 + d_o))), n_sl = (l_s / l_obj) n_pL + 1,
/// each rounded up so that the detection requirement is guaranteed (a value within 1e-9 of an
/// integer counts as that integer). kInvalidInput for non-finite, non-positive sizes or point
/// counts, or a negative distance.
[[nodiscard]] SizingStatus size_sensor_shell(const SizingInput& in, SizingResult& out) noexcept;

/// eqs. (5.22)–(5.23): p_k = [0, 0, d_k, 1]ᵀ in the spot frame (the beam is the spot's z axis),
/// r_o = T_w_R · T_R_DHi · T_DHi_k · p_k. Transforms are 4×4 homogeneous matrices.
[[nodiscard]] Eigen::Vector3d reconstruct_obstacle(const Eigen::Matrix4d& T_world_robot,
                                                   const Eigen::Matrix4d& T_robot_link,
                                                   const Eigen::Matrix4d& T_link_spot,
                                                   double d_m) noexcept;

}  // namespace tcss::control

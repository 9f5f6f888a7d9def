// Kinematics of the two 7-DoF arms; conventions in kinematics.hpp and docs/robot-model.md.
#include "control/kinematics.hpp"

#include <cmath>
#include <numbers>

namespace tcss::control {

namespace {

/// Points whose linear-velocity Jacobians the kinematics needs: the origins of the 7 joint
/// frames (the link tips) and the TCP.
inline constexpr int kPoints = kJoints + 1;

/// R <- R * Rot(axis, angle). Axes along +-z (all joints of the usual URDF models) take the
/// short path: only the first two columns change.
inline void rotate_about_axis(Mat3& R, const Vec3& axis, double angle_rad) noexcept {
  if (axis.x() == 0.0 && axis.y() == 0.0) {
    const double s = std::sin(axis.z() * angle_rad);
    const double c = std::cos(axis.z() * angle_rad);
    const Vec3 x = R.col(0);
    const Vec3 y = R.col(1);
    R.col(0) = c * x + s * y;
    R.col(1) = c * y - s * x;
  } else {
    R = R * Eigen::AngleAxisd(angle_rad, axis).toRotationMatrix();
  }
}

}  // namespace

Mat3 skew(const Vec3& v) noexcept {
  Mat3 S;
  S << 0.0, -v.z(), v.y(),  //
      v.z(), 0.0, -v.x(),   //
      -v.y(), v.x(), 0.0;
  return S;
}

Vec3 euler_xyz_from_rotation(const Mat3& R) noexcept {
  // R = Rx(phi) Ry(theta) Rz(psi):
  //   R(0,2) = s_theta, R(1,2) = -s_phi c_theta, R(2,2) = c_phi c_theta,
  //   R(0,1) = -c_theta s_psi, R(0,0) = c_theta c_psi.
  const double c_theta = std::sqrt(R(1, 2) * R(1, 2) + R(2, 2) * R(2, 2));
  const double theta = std::atan2(R(0, 2), c_theta);
  double phi = 0.0;
  double psi = 0.0;
  if (c_theta > 1e-10) {
    phi = std::atan2(-R(1, 2), R(2, 2));
    psi = std::atan2(-R(0, 1), R(0, 0));
  } else {
    // Gimbal lock: only phi +- psi is defined; take psi = 0, then R(2,1) = s_phi,
    // R(1,1) = c_phi.
    phi = std::atan2(R(2, 1), R(1, 1));
  }
  return {phi, theta, psi};
}

Mat3 rotation_from_euler_xyz(const Vec3& euler_rad) noexcept {
  return (Eigen::AngleAxisd(euler_rad.x(), Vec3::UnitX()) *
          Eigen::AngleAxisd(euler_rad.y(), Vec3::UnitY()) *
          Eigen::AngleAxisd(euler_rad.z(), Vec3::UnitZ()))
      .toRotationMatrix();
}

Mat3 euler_xyz_rate_matrix(const Vec3& euler_rad) noexcept {
  // omega = phi_dot x + theta_dot Rx(phi) y + psi_dot Rx(phi) Ry(theta) z.
  const double sp = std::sin(euler_rad.x());
  const double cp = std::cos(euler_rad.x());
  const double st = std::sin(euler_rad.y());
  const double ct = std::cos(euler_rad.y());
  Mat3 T;
  T << 1.0, 0.0, st,      //
      0.0, cp, -sp * ct,  //
      0.0, sp, cp * ct;
  return T;
}

bool analytic_task_jacobian(const ArmKinematics& arm, TaskJacobian& J_A) noexcept {
  const double sp = std::sin(arm.x_task(3));
  const double cp = std::cos(arm.x_task(3));
  const double st = std::sin(arm.x_task(4));
  const double ct = std::cos(arm.x_task(4));
  if (std::abs(ct) < 1e-6) return false;
  // Closed-form inverse of euler_xyz_rate_matrix (det = c_theta).
  Mat3 T_inv;
  T_inv << ct, sp * st, -cp * st,  //
      0.0, cp * ct, sp * ct,       //
      0.0, -sp, cp;
  T_inv /= ct;
  J_A = arm.J_task;
  J_A.middleRows<3>(3).noalias() = T_inv * arm.J_task.middleRows<3>(3);
  return true;
}

Vec3 orientation_error(const Mat3& R_ref, const Mat3& R) noexcept {
  const Eigen::AngleAxisd aa(R_ref * R.transpose());
  return aa.angle() * aa.axis();
}

namespace {

/// The atan2 arguments of eq. (2.1) and the radius of the elbow's circle; false when the
/// shoulder and the wrist coincide. swivel_angle and the degeneracy test of
/// task_jacobian_rate share these expressions, so both decide alike, bit for bit.
struct SwivelArgs {
  double a = 0.0;
  double b = 0.0;
  double radius_m = 0.0;
};
inline bool swivel_args(const Vec3& r_shoulder_m, const Vec3& r_elbow_m, const Vec3& r_wrist_m,
                        const Vec3& z_axis, SwivelArgs& out) noexcept {
  // eq. (2.1): e = E - O, w = (W - O)/|W - O|, p = (I - w w^T) e,
  // sw = atan2(w . (z x p), -z . p) + pi/2.
  const Vec3 e = r_elbow_m - r_shoulder_m;
  const Vec3 d = r_wrist_m - r_shoulder_m;
  const double d_norm = d.norm();
  if (!(d_norm > 1e-12)) return false;
  const Vec3 w = d / d_norm;
  const Vec3 p = e - w.dot(e) * w;
  out.a = w.dot(z_axis.cross(p));
  out.b = -z_axis.dot(p);
  out.radius_m = std::sqrt(out.a * out.a + out.b * out.b);
  return true;
}

/// swivel_angle(...).degenerate without the angle.
inline bool swivel_degenerate(const Vec3& r_shoulder_m, const Vec3& r_elbow_m,
                              const Vec3& r_wrist_m, const Vec3& z_axis) noexcept {
  SwivelArgs s;
  if (!swivel_args(r_shoulder_m, r_elbow_m, r_wrist_m, z_axis, s)) return true;
  return s.radius_m < kSwivelDegenerateRadiusMetres;
}

}  // namespace

SwivelAngle swivel_angle(const Vec3& r_shoulder_m, const Vec3& r_elbow_m, const Vec3& r_wrist_m,
                         const Vec3& z_axis) noexcept {
  SwivelAngle out;
  SwivelArgs s;
  if (!swivel_args(r_shoulder_m, r_elbow_m, r_wrist_m, z_axis, s)) {
    out.sw_rad = std::numbers::pi / 2.0;
    out.degenerate = true;
    return out;
  }
  out.radius_m = s.radius_m;
  out.degenerate = out.radius_m < kSwivelDegenerateRadiusMetres;
  out.sw_rad = std::atan2(s.a, s.b) + std::numbers::pi / 2.0;
  return out;
}

SwivelAngle swivel_jacobian(const Vec3& r_shoulder_m, const Vec3& r_elbow_m, const Vec3& r_wrist_m,
                            const Vec3& z_axis, const PointJacobian& J_shoulder,
                            const PointJacobian& J_elbow, const PointJacobian& J_wrist,
                            JointRow& row) noexcept {
  // With p = e - (w.e) w the atan2 arguments of eq. (2.1) simplify to
  //   a = w . (z x p) = e . (w x z),   b = -z . p = -z . e + (w . e)(w . z),
  // and sw = atan2(a, b) + pi/2 gives d(sw) = (b da - a db) / (a^2 + b^2), where
  //   da = (w x z) . de + (z x e) . dw,
  //   db = -z . de + (w . z)(e . dw + w . de) + (w . e)(z . dw),
  //   de = (J_E - J_O) qdot,  dw = (I - w w^T)(J_W - J_O) qdot / |W - O|.
  const SwivelAngle out = swivel_angle(r_shoulder_m, r_elbow_m, r_wrist_m, z_axis);
  if (out.degenerate) {
    row.setZero();
    return out;
  }
  const Vec3 e = r_elbow_m - r_shoulder_m;
  const Vec3 d = r_wrist_m - r_shoulder_m;
  const double d_norm = d.norm();
  const Vec3 w = d / d_norm;
  const double a = e.dot(w.cross(z_axis));
  const double b = -z_axis.dot(e) + w.dot(e) * w.dot(z_axis);

  const PointJacobian J_e = J_elbow - J_shoulder;
  PointJacobian J_w;
  J_w.noalias() = ((Mat3::Identity() - w * w.transpose()) / d_norm) * (J_wrist - J_shoulder);

  const Vec3 wxz = w.cross(z_axis);
  const Vec3 zxe = z_axis.cross(e);
  const double wz = w.dot(z_axis);
  const double we = w.dot(e);
  JointRow da;
  da.noalias() = wxz.transpose() * J_e;
  da.noalias() += zxe.transpose() * J_w;
  const Vec3 db_e = -z_axis + wz * w;      // coefficient of de
  const Vec3 db_w = wz * e + we * z_axis;  // coefficient of dw
  JointRow db;
  db.noalias() = db_e.transpose() * J_e;
  db.noalias() += db_w.transpose() * J_w;
  row = (b * da - a * db) / (a * a + b * b);
  return out;
}

KinematicsStatus compute_arm_kinematics(
    const ArmModel& arm, const JointVec& q_rad, const JointVec& qdot_radps, ArmKinematics& out,
    KinematicsParts parts, std::array<Eigen::Isometry3d, kLinks>* T_world_link) noexcept {
  if (!q_rad.allFinite() || !qdot_radps.allFinite()) return KinematicsStatus::kNonFiniteInput;
  const bool all = parts == KinematicsParts::kAll;
  const bool geometry_only = parts == KinematicsParts::kGeometry;

  // Forward kinematics: joint i frame = parent * T_parent_joint(i) * Rot(axis_i, q_i).
  std::array<Vec3, kPoints> r_m;      // joint frame origins, then the TCP
  std::array<Vec3, kJoints> z_world;  // joint axes in the world frame
  Mat3 R = arm.T_world_base.linear();
  Vec3 t = arm.T_world_base.translation();
  for (int i = 0; i < kJoints; ++i) {
    const JointModel& j = arm.joints[static_cast<std::size_t>(i)];
    t += R * j.T_parent_joint.translation();
    R = R * j.T_parent_joint.linear();
    r_m[static_cast<std::size_t>(i)] = t;
    z_world[static_cast<std::size_t>(i)] = R * j.axis;
    rotate_about_axis(R, j.axis, q_rad(i));
    if (T_world_link != nullptr) {
      // The same R and t as compute_link_frames: the link frames come for free.
      Eigen::Isometry3d& T = (*T_world_link)[static_cast<std::size_t>(i)];
      T.linear() = R;
      T.translation() = t;
      T.makeAffine();
    }
  }
  const Vec3 r_tcp = t + R * arm.T_last_tcp.translation();
  const Mat3 R_tcp = R * arm.T_last_tcp.linear();
  r_m[kJoints] = r_tcp;

  // Linear-velocity Jacobian of point k: column j = z_j x (r_k - r_j) for the joints before
  // it (j < k), zero for the others (joint k passes through its own origin).
  // kTask needs only the points of the TCP and of the swivel angle's joints.
  const auto s = static_cast<std::size_t>(arm.swivel.shoulder);
  const auto e = static_cast<std::size_t>(arm.swivel.elbow);
  const auto w = static_cast<std::size_t>(arm.swivel.wrist);
  std::array<PointJacobian, kPoints> J_points;
  for (int k = 0; k < kPoints; ++k) {
    const auto uk = static_cast<std::size_t>(k);
    if (geometry_only || (!all && k != kJoints && uk != s && uk != e && uk != w)) continue;
    PointJacobian& J = J_points[uk];
    const Vec3& r_k = r_m[static_cast<std::size_t>(k)];
    for (int j = 0; j < kJoints; ++j) {
      if (j < k) {
        J.col(j) =
            z_world[static_cast<std::size_t>(j)].cross(r_k - r_m[static_cast<std::size_t>(j)]);
      } else {
        J.col(j).setZero();
      }
    }
  }

  // Point velocities v_k = J_k qdot = sum_{j<k} qdot_j z_j x (r_k - r_j)
  //                                 = omega_k x r_k - m_k,
  // with the running sums omega_k = sum_{j<k} qdot_j z_j and m_k = sum_{j<k} qdot_j z_j x r_j.
  std::array<Vec3, kPoints> v_mps;
  Vec3 omega = Vec3::Zero();
  Vec3 moment = Vec3::Zero();
  for (int k = 0; all && k < kPoints; ++k) {
    const auto uk = static_cast<std::size_t>(k);
    v_mps[uk] = omega.cross(r_m[uk]) - moment;
    if (k < kJoints) {
      const Vec3 w_k = qdot_radps(k) * z_world[uk];
      omega += w_k;
      moment += w_k.cross(r_m[uk]);
    }
  }

  // Link segments: link i from joint i's origin to joint i+1's origin (link 7 to the TCP), the
  // tips of eq. (3.4) with their velocities and the Jacobians of eq. (3.9).
  for (int i = 0; (all || geometry_only) && i < kLinks; ++i) {
    const auto ui = static_cast<std::size_t>(i);
    LinkSegment& link = out.links[ui];
    link.r_start_m = r_m[ui];
    link.r_end_m = r_m[ui + 1];
    link.radius_m = arm.link_radius_m[ui];
    if (geometry_only) continue;
    link.J_start = J_points[ui];
    link.J_end = J_points[ui + 1];
    link.v_start_mps = v_mps[ui];
    link.v_end_mps = v_mps[ui + 1];
  }

  out.T_world_tcp.linear() = R_tcp;
  out.T_world_tcp.translation() = r_tcp;
  out.r_shoulder_m = r_m[s];
  out.r_elbow_m = r_m[e];
  out.r_wrist_m = r_m[w];
  if (geometry_only) return KinematicsStatus::kOk;

  // Geometric TCP Jacobian: linear rows z_j x (r_tcp - r_j), angular rows z_j.
  out.J_tcp.topRows<3>() = J_points[kJoints];
  for (int j = 0; j < kJoints; ++j)
    out.J_tcp.block<3, 1>(3, j) = z_world[static_cast<std::size_t>(j)];

  // Swivel angle, eq. (2.1), from the origins of the configured shoulder, elbow and wrist
  // joints; z is the arm base's z axis.
  const Vec3 z_base = arm.T_world_base.linear().col(2);
  JointRow sw_row;
  const SwivelAngle sw = swivel_jacobian(r_m[s], r_m[e], r_m[w], z_base, J_points[s], J_points[e],
                                         J_points[w], sw_row);

  // Task coordinates and Jacobian over v = [vx vy vz wx wy wz sw] (eq. 5.24).
  out.x_task.head<3>() = r_tcp;
  out.x_task.segment<3>(3) = euler_xyz_from_rotation(R_tcp);
  out.x_task(6) = sw.sw_rad;
  out.J_task.topRows<kTcpDim>() = out.J_tcp;
  out.J_task.row(6) = sw_row;

  return sw.degenerate ? KinematicsStatus::kSwivelDegenerate : KinematicsStatus::kOk;
}

void copy_task_part(const ArmKinematics& from, ArmKinematics& to) noexcept {
  to.T_world_tcp = from.T_world_tcp;
  to.x_task = from.x_task;
  to.J_task = from.J_task;
  to.J_tcp = from.J_tcp;
  to.r_shoulder_m = from.r_shoulder_m;
  to.r_elbow_m = from.r_elbow_m;
  to.r_wrist_m = from.r_wrist_m;
}

KinematicsStatus compute_link_frames(const ArmModel& arm, const JointVec& q_rad,
                                     std::array<Eigen::Isometry3d, kLinks>& T_world_link) noexcept {
  if (!q_rad.allFinite()) return KinematicsStatus::kNonFiniteInput;
  Mat3 R = arm.T_world_base.linear();
  Vec3 t = arm.T_world_base.translation();
  for (int i = 0; i < kJoints; ++i) {
    const JointModel& j = arm.joints[static_cast<std::size_t>(i)];
    t += R * j.T_parent_joint.translation();
    R = R * j.T_parent_joint.linear();
    rotate_about_axis(R, j.axis, q_rad(i));
    Eigen::Isometry3d& T = T_world_link[static_cast<std::size_t>(i)];
    T.linear() = R;
    T.translation() = t;
    T.makeAffine();
  }
  return KinematicsStatus::kOk;
}

void point_jacobian(const ArmKinematics& k, int link, const Vec3& r_world_m,
                    PointJacobian& J) noexcept {
  for (int j = 0; j < kJoints; ++j) {
    if (j <= link) {
      const Vec3 z_j = k.J_tcp.block<3, 1>(3, j);
      J.col(j) = z_j.cross(r_world_m - k.links[static_cast<std::size_t>(j)].r_start_m);
    } else {
      J.col(j).setZero();
    }
  }
}

std::array<KinematicsStatus, kArms> compute_robot_kinematics(
    const RobotModel& model, const std::array<JointVec, kArms>& q_rad,
    const std::array<JointVec, kArms>& qdot_radps, std::array<ArmKinematics, kArms>& out) noexcept {
  std::array<KinematicsStatus, kArms> status{};
  for (std::size_t a = 0; a < static_cast<std::size_t>(kArms); ++a) {
    status[a] = compute_arm_kinematics(model.arms[a], q_rad[a], qdot_radps[a], out[a]);
  }
  return status;
}

namespace {

/// Position, velocity and Jacobian of point p of the kinematics (0..6: joint origins, 7: TCP).
struct PointState {
  const Vec3* r;
  const Vec3* v;
  const PointJacobian* J;
};

PointState point_state(const ArmKinematics& k, int p) noexcept {
  if (p < kJoints) {
    const LinkSegment& l = k.links[static_cast<std::size_t>(p)];
    return {&l.r_start_m, &l.v_start_mps, &l.J_start};
  }
  const LinkSegment& l = k.links[kLinks - 1];
  return {&l.r_end_m, &l.v_end_mps, &l.J_end};
}

/// d/dt of point p's Jacobian: column j < p is (ω_j × z_j) × (r_p − r_j) + z_j × (v_p − v_j).
void point_jacobian_rate(const ArmKinematics& k, const std::array<Vec3, kJoints>& zdot, int p,
                         PointJacobian& Jd) noexcept {
  const PointState s = point_state(k, p);
  for (int j = 0; j < kJoints; ++j) {
    if (j < p) {
      const LinkSegment& lj = k.links[static_cast<std::size_t>(j)];
      const Vec3 z_j = k.J_tcp.block<3, 1>(3, j);
      Jd.col(j) = zdot[static_cast<std::size_t>(j)].cross(*s.r - lj.r_start_m) +
                  z_j.cross(*s.v - lj.v_start_mps);
    } else {
      Jd.col(j).setZero();
    }
  }
}

}  // namespace

void task_jacobian_rate(const ArmModel& arm, const ArmKinematics& k, const JointVec& qdot_radps,
                        TaskJacobian& Jdot) noexcept {
  // ż_j = ω_j × z_j, ω_j = Σ_{i<j} q̇_i z_i.
  std::array<Vec3, kJoints> zdot;
  Vec3 omega = Vec3::Zero();
  for (int j = 0; j < kJoints; ++j) {
    const Vec3 z_j = k.J_tcp.block<3, 1>(3, j);
    zdot[static_cast<std::size_t>(j)] = omega.cross(z_j);
    omega += qdot_radps(j) * z_j;
  }
  PointJacobian Jd_tcp;
  point_jacobian_rate(k, zdot, kJoints, Jd_tcp);
  Jdot.topRows<3>() = Jd_tcp;
  for (int j = 0; j < kJoints; ++j)
    Jdot.block<3, 1>(3, j) = zdot[static_cast<std::size_t>(j)];

  // Swivel row (see swivel_jacobian): row = (b da − a db)/N, N = a² + b², with da, db the
  // gradients of eq. (2.1)'s atan2 arguments; its rate is
  //   (ḃ da + b ḋa − ȧ db − a ḋb)/N − row Ṅ/N,  Ṅ = 2(a ȧ + b ḃ),  ȧ = da q̇, ḃ = db q̇.
  const PointState O = point_state(k, arm.swivel.shoulder);
  const PointState E = point_state(k, arm.swivel.elbow);
  const PointState W = point_state(k, arm.swivel.wrist);
  const Vec3 z = arm.T_world_base.linear().col(2);
  // The same test as the kinematics' (a zero swivel row there, a zero rate here).
  if (swivel_degenerate(*O.r, *E.r, *W.r, z)) {
    Jdot.row(6).setZero();
    return;
  }
  const Vec3 e = *E.r - *O.r;
  const Vec3 d = *W.r - *O.r;
  const double d_norm = d.norm();
  PointJacobian Jd_O;
  PointJacobian Jd_E;
  PointJacobian Jd_W;
  point_jacobian_rate(k, zdot, arm.swivel.shoulder, Jd_O);
  point_jacobian_rate(k, zdot, arm.swivel.elbow, Jd_E);
  point_jacobian_rate(k, zdot, arm.swivel.wrist, Jd_W);

  // Every row here is a sum of vᵀJ_e, vᵀD, vᵀJ̇_e and vᵀḊ with J_e = J_E − J_O, D = J_W − J_O:
  // J_w = P D / |d| with P = I − w wᵀ, so vᵀJ_w = (P v / |d|)ᵀ D (P is symmetric), and
  // J̇_w = (Ṗ D + P Ḋ)/|d| − (|d|˙/|d|) J_w with Ṗ = −(ẇ wᵀ + w ẇᵀ). Only 3-vectors are formed.
  const Vec3 w = d / d_norm;
  const double a = e.dot(w.cross(z));
  const double b = -z.dot(e) + w.dot(e) * w.dot(z);
  const auto P_times = [&w](const Vec3& v) noexcept { return Vec3(v - w.dot(v) * w); };
  const Vec3 e_dot = *E.v - *O.v;
  const Vec3 d_dot = *W.v - *O.v;
  const double d_norm_dot = w.dot(d_dot);
  const Vec3 w_dot = P_times(d_dot) / d_norm;
  const auto P_dot_times = [&w, &w_dot](const Vec3& v) noexcept {
    return Vec3(-(w_dot * w.dot(v) + w * w_dot.dot(v)));
  };
  const Vec3 wxz = w.cross(z);
  const Vec3 zxe = z.cross(e);
  const double wz = w.dot(z);
  const double we = w.dot(e);
  const Vec3 db_e = -z + wz * w;      // ∂b/∂e
  const Vec3 db_w = wz * e + we * z;  // ∂b/∂w
  // da = αaᵀJ_e + βaᵀD, db = αbᵀJ_e + βbᵀD.
  const Vec3& alpha_a = wxz;
  const Vec3 beta_a = P_times(zxe) / d_norm;
  const Vec3& alpha_b = db_e;
  const Vec3 beta_b = P_times(db_w) / d_norm;
  const double a_dot = alpha_a.dot(e_dot) + beta_a.dot(d_dot);
  const double b_dot = alpha_b.dot(e_dot) + beta_b.dot(d_dot);
  // ḋa = γaᵀJ_e + αaᵀJ̇_e + δaᵀD + βaᵀḊ, and the same for b.
  const Vec3 gamma_a = w_dot.cross(z);
  const Vec3 delta_a =
      (P_times(z.cross(e_dot)) + P_dot_times(zxe)) / d_norm - (d_norm_dot / d_norm) * beta_a;
  const double wz_dot = w_dot.dot(z);
  const double we_dot = w_dot.dot(e) + w.dot(e_dot);
  const Vec3 gamma_b = wz_dot * w + wz * w_dot;                // d/dt ∂b/∂e
  const Vec3 db_w_dot = wz_dot * e + wz * e_dot + we_dot * z;  // d/dt ∂b/∂w
  const Vec3 delta_b =
      (P_times(db_w_dot) + P_dot_times(db_w)) / d_norm - (d_norm_dot / d_norm) * beta_b;
  const double N = a * a + b * b;
  const double N_dot = 2.0 * (a * a_dot + b * b_dot);
  const double s = N_dot / N;
  // row = (b da − a db)/N; its rate is (ḃ da + b ḋa − ȧ db − a ḋb)/N − row Ṅ/N.
  const Vec3 row_e = (b * alpha_a - a * alpha_b) / N;
  const Vec3 row_d = (b * beta_a - a * beta_b) / N;
  const Vec3 c_e = (b_dot * alpha_a + b * gamma_a - a_dot * alpha_b - a * gamma_b) / N - s * row_e;
  const Vec3 c_d = (b_dot * beta_a + b * delta_a - a_dot * beta_b - a * delta_b) / N - s * row_d;
  const PointJacobian J_e = *E.J - *O.J;
  const PointJacobian D = *W.J - *O.J;
  Jdot.row(6).noalias() = c_e.transpose() * J_e;
  Jdot.row(6).noalias() += c_d.transpose() * D;
  Jdot.row(6).noalias() += row_e.transpose() * (Jd_E - Jd_O);
  Jdot.row(6).noalias() += row_d.transpose() * (Jd_W - Jd_O);
}

Eigen::Matrix<double, kTcpDim, 1> relative_jacobian_rate_qdot(
    const ArmKinematics& left, const ArmKinematics& right, const JointVec& qd_left,
    const JointVec& qd_right, const TaskJacobian& Jdot_left,
    const TaskJacobian& Jdot_right) noexcept {
  const Mat3 R_L_T = left.T_world_tcp.linear().transpose();
  const Vec3 p_rel = R_L_T * (right.T_world_tcp.translation() - left.T_world_tcp.translation());
  const Vec3 v_L = left.J_tcp.topRows<3>() * qd_left;
  const Vec3 w_L = left.J_tcp.bottomRows<3>() * qd_left;
  const Vec3 v_R = right.J_tcp.topRows<3>() * qd_right;
  const Vec3 w_R = right.J_tcp.bottomRows<3>() * qd_right;
  const Vec3 a_L = Jdot_left.topRows<3>() * qd_left;
  const Vec3 al_L = Jdot_left.middleRows<3>(3) * qd_left;
  const Vec3 a_R = Jdot_right.topRows<3>() * qd_right;
  const Vec3 al_R = Jdot_right.middleRows<3>(3) * qd_right;
  const Vec3 dv = v_R - v_L;
  const Vec3 dw = w_R - w_L;
  const Vec3 wL_in_L = R_L_T * w_L;
  const Vec3 p_rel_dot = R_L_T * dv + p_rel.cross(wL_in_L);
  Eigen::Matrix<double, kTcpDim, 1> out;
  out.head<3>() =
      R_L_T * (a_R - a_L - w_L.cross(dv)) + p_rel_dot.cross(wL_in_L) + p_rel.cross(R_L_T * al_L);
  out.tail<3>() = R_L_T * (al_R - al_L - w_L.cross(dw));
  return out;
}

Eigen::Isometry3d relative_pose(const ArmKinematics& left, const ArmKinematics& right) noexcept {
  const Mat3 R_L_T = left.T_world_tcp.linear().transpose();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R_L_T * right.T_world_tcp.linear();
  T.translation() = R_L_T * (right.T_world_tcp.translation() - left.T_world_tcp.translation());
  return T;
}

void relative_jacobian(const ArmKinematics& left, const ArmKinematics& right,
                       RelativeJacobian& J_rel) noexcept {
  // eq. (6.7): d/dt p_rel = R_L^T (v_R - v_L) + S(p_rel) R_L^T omega_L,
  //            omega_rel  = R_L^T (omega_R - omega_L).
  const Mat3 R_L_T = left.T_world_tcp.linear().transpose();
  const Vec3 p_rel = R_L_T * (right.T_world_tcp.translation() - left.T_world_tcp.translation());
  const Mat3 S_R_L_T = skew(p_rel) * R_L_T;
  const auto Jv_L = left.J_tcp.topRows<3>();
  const auto Jw_L = left.J_tcp.bottomRows<3>();
  const auto Jv_R = right.J_tcp.topRows<3>();
  const auto Jw_R = right.J_tcp.bottomRows<3>();
  J_rel.block<3, kJoints>(0, 0).noalias() = -R_L_T * Jv_L;
  J_rel.block<3, kJoints>(0, 0).noalias() += S_R_L_T * Jw_L;
  J_rel.block<3, kJoints>(0, kJoints).noalias() = R_L_T * Jv_R;
  J_rel.block<3, kJoints>(3, 0).noalias() = -R_L_T * Jw_L;
  J_rel.block<3, kJoints>(3, kJoints).noalias() = R_L_T * Jw_R;
}

}  // namespace tcss::control

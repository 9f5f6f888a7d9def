// The motion generator of the emulated IRC5, one per arm: it turns MoveAbsJ / MoveJ / MoveL
// into joint set points (q_ref_ic, qdot_ref_ic) every 4 ms (docs/irc5-emulator.md).
//
// Every move is a geometric path q(u), u in [0, 1], planned once when the move starts and
// stored in preallocated samples:
//  - MoveAbsJ / MoveJ: the straight line in joint space from the start to the target (MoveJ's
//    robtarget is converted to joints by inverse kinematics; its arm angle is chosen among a
//    free-swivel solution and the start's swivel +- k 30 deg, farthest from the joint limits);
//  - MoveL: the TCP's straight line at constant speed with the orientation slerped, the swivel
//    angle (eq. 2.1) of the start held, sampled every <= 1 mm / 0.5 deg and converted to
//    joints by inverse kinematics seeded from the previous sample (irc5_ik.hpp); if no line
//    exists with the swivel held, the arm angle is left free along it. Between samples q(u)
//    is a cubic Hermite (Catmull-Rom) curve, so qdot is continuous.
// Time scaling is separate from the path: an online trapezoidal profile of the path speed
// du/dt with limits derived from the programmed TCP speed (vN, vmax) and the robot model's
// joint velocity and acceleration limits. A speed override scales the cruise speed only, so
// the path stays the same; StopMove brakes along the path, StorePath / RestoPath keep the
// path and the point where it stopped, StartMove accelerates again (section 4.4.4).
#pragma once

#include <cstdint>
#include <vector>

#include "control/arm_types.hpp"
#include "control/robot_model.hpp"
#include "sim/irc5_ik.hpp"

namespace tcss::sim {

/// Samples of one planned path (MoveL at 1 mm steps: 2 m of straight line).
inline constexpr int kMaxPathSamples = 2049;
/// The motion generator's period: the open controller's 250 Hz set-point rate (section 4.5).
inline constexpr double kMotionTickS = 0.004;
/// Fraction of the robot model's joint velocity and acceleration limits the planner uses.
inline constexpr double kJointLimitUse = 0.95;
/// Largest TCP orientation speed of MoveL (RAPID's default v_ori), rad/s.
inline constexpr double kMaxOrientationSpeedRadps = 500.0 * 3.14159265358979323846 / 180.0;
/// Largest TCP speed (vmax), mm/s.
inline constexpr double kMaxTcpSpeedMmps = 7000.0;
/// Largest joint change between two MoveL samples; a bigger jump is a configuration flip.
inline constexpr double kMaxSampleJumpRad = 0.1;

enum class PlanStatus : std::uint8_t {
  kOk = 0,
  kIkFailed,       ///< no inverse-kinematics solution (at `fraction` of the path)
  kTooLong,        ///< the path needs more than kMaxPathSamples samples
  kJump,           ///< the joint path jumps between samples (a configuration flip)
  kOutsideLimits,  ///< a joint target outside the joint limits
};
[[nodiscard]] const char* plan_status_name(PlanStatus s) noexcept;

struct PlanResult {
  PlanStatus status = PlanStatus::kOk;
  double fraction = 0.0;  ///< where along the path planning failed, 0..1
  int joint = -1;         ///< the joint concerned (kOutsideLimits, kJump), 0-based
  IkResult ik{};          ///< the failed inverse kinematics (kIkFailed)
};

/// Path-speed limits of a planned path: |du/dt| <= ud_max, |d2u/dt2| <= udd_max.
struct PathLimits {
  double ud_max = 0.0;
  double udd_max = 0.0;
};

class ArmMotion {
 public:
  /// Init time: stores the arm model, allocates the path samples, holds q0.
  void init(const control::ArmModel& arm, const control::JointVec& q0);

  /// Plans a joint-interpolated move from the current set point to q_target at TCP speed
  /// speed_mmps (vmax: joint limits only). @rt_safe
  [[nodiscard]] PlanResult plan_joint(const control::JointVec& q_target, double speed_mmps,
                                      bool vmax) noexcept;
  /// Plans a MoveL to `target` (its swivel_rad is ignored: the start's swivel is held). @rt_safe
  [[nodiscard]] PlanResult plan_linear(const Eigen::Isometry3d& T_world_target, double speed_mmps,
                                       bool vmax) noexcept;
  /// Joints reaching `T_world_target` with the current swivel angle, for MoveJ: inverse
  /// kinematics from the current set point, else continued along the TCP's straight line.
  /// @rt_safe
  [[nodiscard]] PlanResult solve_target(const Eigen::Isometry3d& T_world_target,
                                        control::JointVec& q_target) noexcept;

  /// The limits of the planned path (before any override).
  [[nodiscard]] PathLimits planned_limits() const noexcept { return planned_; }
  /// Starts the planned path with these limits (a synchronised pair shares the slower one's).
  /// @rt_safe
  void start(const PathLimits& lim) noexcept;

  /// One 4 ms step of the path-speed profile. `speed_scale` (0..1) is the product of the
  /// operator's override and SpeedRefresh. @rt_safe
  void tick(double dt_s, double speed_scale) noexcept;

  // The RAPID instructions of the suspension routine (section 4.4.4). @rt_safe
  void stop_move() noexcept { stop_requested_ = true; }    ///< StopMove: brake along the path
  void start_move() noexcept { stop_requested_ = false; }  ///< StartMove
  void store_path() noexcept;                              ///< StorePath
  void clear_path() noexcept;                              ///< ClearPath
  void resto_path() noexcept;                              ///< RestoPath

  [[nodiscard]] bool moving() const noexcept { return active_ && u_ < 1.0; }
  /// The path of the current move is finished (or nothing is planned).
  [[nodiscard]] bool idle() const noexcept { return !active_ && !stored_; }
  /// At rest: path speed zero.
  [[nodiscard]] bool at_rest() const noexcept { return ud_ == 0.0; }
  [[nodiscard]] double path_param() const noexcept { return u_; }
  [[nodiscard]] double path_speed() const noexcept { return ud_; }
  [[nodiscard]] const control::JointVec& q() const noexcept { return q_; }
  [[nodiscard]] const control::JointVec& qd() const noexcept { return qd_; }
  /// The last MoveL could not hold the swivel angle (no solution along the line with it
  /// held) and was planned with the arm angle free (the TCP path is the same).
  [[nodiscard]] bool swivel_released() const noexcept { return swivel_released_; }
  /// The swivel angle held by MoveL and MoveJ: the one of the current set point.
  [[nodiscard]] double current_swivel() const noexcept;

 private:
  void evaluate() noexcept;
  void finish_plan(int n) noexcept;
  [[nodiscard]] PlanResult sample_line(const Eigen::Isometry3d& T0, const Eigen::Isometry3d& T1,
                                       double swivel, int n, bool store, bool free_swivel) noexcept;

  const control::ArmModel* arm_ = nullptr;
  std::vector<control::JointVec> samples_;  // allocated once by init()
  int n_samples_ = 0;
  PathLimits planned_{};
  PathLimits lim_{};
  bool active_ = false;  // a path is being followed (current path level)
  bool stored_ = false;  // StorePath holds the path (suspension)
  bool stop_requested_ = false;
  bool swivel_released_ = false;
  double u_ = 0.0;
  double ud_ = 0.0;
  double stored_u_ = 0.0;
  control::JointVec q_ = control::JointVec::Zero();
  control::JointVec qd_ = control::JointVec::Zero();
};

}  // namespace tcss::sim

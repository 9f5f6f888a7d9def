// SensorPath: the sensing phase of the 4 ms tick (docs/architecture.md). It owns the sensor
// boards' receiver (drivers/ir_board/ir_boards_rx.hpp), the sensing stage (firmware/sensing.hpp)
// and the depth-camera input, and turns each tick's readings into the tick's ObstacleSet using
// the arms' measured pose (forward kinematics of both arms from the axes feedback, 0x090/0x091).
// Each reading is placed with the pose measured when it arrived: the newest feedback of each
// arm received at or before the reading (docs/sensor-model.md, "The pose of a reading").
//
// It runs inside the control task, right after the links phase, rather than as a task of its
// own: the tick then stays a pure function of the frames assigned to it (inputs by timestamp),
// the obstacle set is built from the same feedback frames that the control law sees, and no
// ring hop adds a tick of latency. Its cost is bounded (at most IrBoardsRx::kMaxReadingsPerTick
// readings, each a fixed number of GJK queries, and one kinematics pass per arm for each run of
// readings that share a pose, at most kPoseHistory + 1 per arm) and measured in tests/bench.
// ObstacleRing (firmware/sensing.hpp) stays declared for a build that moves it to a task of its
// own.
//
// Created at init (may allocate); every per-tick member is @rt_safe.
#pragma once

#include <array>
#include <cstdint>

#include "control/robot_model.hpp"
#include "drivers/ir_board/ir_boards_rx.hpp"
#include "drivers/joint_stream/joint_stream_rx.hpp"
#include "firmware/depth_camera.hpp"
#include "firmware/sensing.hpp"
#include "firmware/telemetry.hpp"

namespace tcss::firmware {

static_assert(kTelemetryBoards == drivers::ir_board::kMaxBoards);

struct SensingConfig {
  bool enabled = false;
  control::RobotModel robot;  ///< arms already placed in the cell (control::apply_robot_base)
  control::WorkCell cell{};
  double filter_tolerance_m = control::kDefaultFilterToleranceM;
  drivers::StreamTimeouts board_timeouts = drivers::ir_board::kBoardTimeouts;
  std::int64_t camera_max_age_ns = kDefaultCameraMaxAgeNs;
};

class SensorPath {
 public:
  explicit SensorPath(const SensingConfig& cfg);

  /// @rt_safe One sensor-bus frame; false when it is no sensor-board frame.
  bool on_frame(const hal::CanFrame& f) noexcept;
  /// @rt_safe One frame taken from the sensor bus, counted in `bus` (rx; unknown_id when it is
  /// no sensor-board frame; an error frame is counted only, the transport reports it).
  void take_frame(const hal::CanFrame& f, BusCounters& bus) noexcept {
    ++bus.rx;
    if (f.is_error()) return;
    if (!on_frame(f)) ++bus.unknown_id;
  }
  /// @rt_safe Sets the boards' cumulative CRC, counter and invalid-frame counts in `bus`.
  void board_errors(BusCounters& bus) const noexcept;

  /// @rt_safe The sensing phase of the tick due at t_due_ns: advances the boards' link states,
  /// takes the measured pose from `feedback`, reconstructs and filters this tick's readings,
  /// adds the camera's newest skeleton and forgets the tick's readings.
  void run(std::int64_t t_due_ns, const drivers::JointStreamRx& feedback) noexcept;

  /// @rt_safe Records when the set was handed to the control stage.
  void stamp_publish(std::int64_t t_ns) noexcept { set_.t_publish_ns = t_ns; }
  /// The tick's obstacle set (valid after run()).
  [[nodiscard]] const ObstacleSet& obstacles() const noexcept { return set_; }
  /// The arms' kinematics at their newest measured pose (valid when have_pose()): link
  /// segments and TCP pose only (control::KinematicsParts::kGeometry).
  [[nodiscard]] const std::array<control::ArmKinematics, control::kArms>& arm_kinematics()
      const noexcept {
    return kin_;
  }
  [[nodiscard]] bool have_pose() const noexcept { return have_pose_; }
  /// Measured poses kept per arm for placing readings at the pose of their arrival: 256 ms of
  /// feedback at one sample per 4 ms tick. A reading older than all of them takes the oldest.
  static constexpr int kPoseHistory = 64;
  /// Runs of readings this tick that took a pose of their own (kinematics computed once per
  /// run for each arm whose pose changed; a few in a normal tick, as the two arms' feedback
  /// frames arrive apart, and more after a stall).
  [[nodiscard]] int pose_groups() const noexcept { return pose_groups_; }
  /// The worst link state of the boards on `arm` (kOperational when all talk).
  [[nodiscard]] drivers::LinkState arm_state(int arm) const noexcept { return arm_state_[arm]; }
  [[nodiscard]] const drivers::ir_board::IrBoardsRx& boards() const noexcept { return rx_; }
  /// Bit a of board_arms(b) is set when board b carries spots of arm a.
  [[nodiscard]] std::uint8_t board_arms(int board) const noexcept { return board_arms_[board]; }

  /// @rt_safe Called by the camera driver's thread only. False (and counted) when full.
  bool push_skeleton_from_non_rt(const SkeletonFrame& f) noexcept { return camera_.try_push(f); }
  [[nodiscard]] std::uint64_t skeleton_drops() const noexcept { return camera_.drops(); }

  /// @rt_safe Copies this tick's figures and the per-board counters into `out`.
  void fill_record(SensingRecord& out) const noexcept;

 private:
  void add_camera_points(std::int64_t t_due_ns) noexcept;
  /// @rt_safe Appends this tick's feedback samples of each arm to the pose history.
  void record_poses(const drivers::JointStreamRx& feedback) noexcept;
  /// @rt_safe The absolute index of the newest pose of `arm` received at or before t_ns (the
  /// oldest kept when none was); at most kPoseHistory steps.
  [[nodiscard]] std::uint64_t pose_at(int arm, std::int64_t t_ns) const noexcept;
  /// @rt_safe As pose_at(), searching forward from pose `from` (the previous reading's): the
  /// readings of a tick, in order, cost kPoseHistory steps together.
  [[nodiscard]] std::uint64_t next_pose(int arm, std::uint64_t from,
                                        std::int64_t t_ns) const noexcept;
  /// @rt_safe Makes kin_[arm], frames_[arm], q_[arm] and qdot_[arm] those of pose `idx` of
  /// `arm` (one kinematics pass, none when they already are).
  void place_arm(int arm, std::uint64_t idx) noexcept;

  struct TimedPose {
    std::int64_t t_rx_ns = 0;
    drivers::JointSample s{};
  };

  control::RobotModel model_;
  SensingStage stage_;
  drivers::ir_board::IrBoardsRx rx_;
  SkeletonRing camera_;
  SkeletonFrame camera_latest_{};
  bool have_camera_ = false;
  std::int64_t camera_max_age_ns_;
  std::array<std::uint8_t, drivers::ir_board::kMaxBoards> board_arms_{};
  std::array<drivers::LinkState, control::kArms> arm_state_{};
  std::array<control::JointVec, control::kArms> q_{};
  std::array<control::JointVec, control::kArms> qdot_{};
  std::array<control::ArmKinematics, control::kArms> kin_{};
  SensingStage::LinkFrames frames_{};
  ObstacleSet set_{};
  bool started_ = false;
  bool have_pose_ = false;
  /// Per arm: the last kPoseHistory measured poses, pose i (absolute) at i % kPoseHistory;
  /// poses_[a] of them received so far; placed_[a] the one kin_[a] is computed at (or none).
  std::array<std::array<TimedPose, kPoseHistory>, control::kArms> history_{};
  std::array<std::uint64_t, control::kArms> poses_{};
  std::array<std::uint64_t, control::kArms> placed_{};
  std::array<bool, control::kArms> have_placed_{};
  int pose_groups_ = 0;
};

}  // namespace tcss::firmware

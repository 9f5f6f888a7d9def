// The sensing stage: spot readings of one tick → obstacle points in the world frame
// (eqs. 5.22–5.23, from the latest measured arm pose) → known-obstacle filtering against both
// arms and the work cell (libccd, control/obstacle_filter.hpp) → an ObstacleSet for the danger
// field. Everything sized at construction; process() is @rt_safe.
//
// Reading codes: NothingInRange gives no point; TooClose (under 8 cm) is taken as an obstacle
// at 8 cm on the beam, the nearest distance the spot can vouch for, so a very close person is
// never ignored; SpotFault gives no point and is counted.
#pragma once

#include <array>
#include <cstdint>

#include "control/obstacle_filter.hpp"
#include "control/robot_model.hpp"
#include "drivers/ir_board/ir_boards_rx.hpp"
#include "hal/spsc_ring.hpp"

namespace tcss::firmware {

inline constexpr int kMaxObstaclePoints = 128;

/// Where an obstacle point came from.
enum class ObstacleSource : std::uint8_t {
  kIrSpot,       ///< an infrared spot's reading, eqs. (5.22)-(5.23)
  kDepthCamera,  ///< a skeleton joint of a depth camera (thesis, section 6.4.2)
};

struct ObstaclePoint {
  control::Vec3 r_o_m = control::Vec3::Zero();
  std::int64_t t_rx_ns = 0;  ///< sample time: the reading's receive time
  std::uint8_t board = 0;
  std::uint8_t spot = 0;
  std::uint8_t arm = 0;  ///< the arm the spot sits on (IR spots only)
  ObstacleSource source = ObstacleSource::kIrSpot;
};

/// All unexplained obstacle points of one tick, with the story of the others (STYLE.md 6).
struct ObstacleSet {
  std::uint64_t seq = 0;
  std::int64_t t_tick_ns = 0;  ///< the tick these readings were assigned to
  std::int64_t t_publish_ns = 0;
  std::array<ObstaclePoint, kMaxObstaclePoints> points{};
  int count = 0;
  std::uint16_t readings = 0;  ///< readings processed this tick
  std::uint16_t own_arm = 0;   ///< discarded: explained by the robot itself
  std::uint16_t fixture = 0;   ///< discarded: explained by the work cell
  std::uint16_t nothing_in_range = 0;
  std::uint16_t too_close = 0;  ///< kept as points at 8 cm
  std::uint16_t spot_faults = 0;
  std::uint16_t unmapped = 0;       ///< board/spot not in the robot's layout
  std::uint16_t overflow = 0;       ///< points beyond kMaxObstaclePoints
  std::uint16_t no_pose = 0;        ///< readings dropped: no measured arm pose yet
  std::uint16_t camera_points = 0;  ///< depth-camera skeleton points among `points`
};

/// Ring between the sensing stage (producer) and the control law (consumer), when they run on
/// different tasks. Depth: 8 ticks.
using ObstacleRing = hal::SpscRing<ObstacleSet, 8>;

class SensingStage {
 public:
  SensingStage(const control::RobotModel& model, const control::WorkCell& cell,
               double tolerance_m = control::kDefaultFilterToleranceM) noexcept;

  /// @rt_safe The readings of `rx` this tick, with both arms at q_meas (their kinematics in
  /// `arms`), into `out`.
  void process(const drivers::ir_board::IrBoardsRx& rx,
               const std::array<control::JointVec, control::kArms>& q_meas,
               const std::array<control::ArmKinematics, control::kArms>& arms,
               std::int64_t t_tick_ns, ObstacleSet& out) noexcept;

  /// The link frames of both arms at the measured pose (control::compute_link_frames).
  using LinkFrames = std::array<std::array<Eigen::Isometry3d, control::kLinks>, control::kArms>;

  /// @rt_safe As above, with the link frames at q_meas already computed (the kinematics' pass
  /// over the joints gives them: control::compute_arm_kinematics).
  void process(const drivers::ir_board::IrBoardsRx& rx, const LinkFrames& T,
               const std::array<control::ArmKinematics, control::kArms>& arms,
               std::int64_t t_tick_ns, ObstacleSet& out) noexcept;

  /// @rt_safe Adds readings [first, last) of `rx` to `out` (started by start_set()), with both
  /// arms at the pose of `T` and `arms`: the pose measured when those readings arrived.
  void process_range(const drivers::ir_board::IrBoardsRx& rx, int first, int last,
                     const LinkFrames& T,
                     const std::array<control::ArmKinematics, control::kArms>& arms,
                     ObstacleSet& out) noexcept;

  /// @rt_safe Starts `out` as the empty set of tick t_tick_ns (process() does this first).
  void start_set(std::int64_t t_tick_ns, ObstacleSet& out) noexcept;

  /// Spots fitted per board, as the robot model wires them (for IrBoardsRx).
  [[nodiscard]] const std::array<std::uint8_t, drivers::ir_board::kMaxBoards>& spots_per_board()
      const noexcept {
    return spots_per_board_;
  }

 private:
  struct SpotRef {
    std::int8_t arm = -1;
    std::int8_t spot = -1;  ///< index into ArmModel::spots
  };
  const control::RobotModel& model_;
  control::WorkCell cell_;
  double tolerance_m_;
  std::array<std::array<SpotRef, 16>, drivers::ir_board::kMaxBoards> map_{};
  std::array<std::uint8_t, drivers::ir_board::kMaxBoards> spots_per_board_{};
  std::uint64_t seq_ = 0;
};

}  // namespace tcss::firmware

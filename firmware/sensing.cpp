#include "firmware/sensing.hpp"

#include <algorithm>

#include "control/kinematics.hpp"
#include "control/sensor_geometry.hpp"

namespace tcss::firmware {

namespace ir = drivers::ir_board;

SensingStage::SensingStage(const control::RobotModel& model, const control::WorkCell& cell,
                           double tolerance_m) noexcept
    : model_(model), cell_(cell), tolerance_m_(tolerance_m) {
  for (int a = 0; a < control::kArms; ++a) {
    const auto& arm = model.arms[static_cast<std::size_t>(a)];
    for (int k = 0; k < arm.spot_count; ++k) {
      const auto& s = arm.spots[static_cast<std::size_t>(k)];
      map_[static_cast<std::size_t>(s.board)][static_cast<std::size_t>(s.index)] =
          SpotRef{static_cast<std::int8_t>(a), static_cast<std::int8_t>(k)};
      auto& n = spots_per_board_[static_cast<std::size_t>(s.board)];
      n = std::max<std::uint8_t>(n, static_cast<std::uint8_t>(s.index + 1));
    }
  }
}

void SensingStage::start_set(std::int64_t t_tick_ns, ObstacleSet& out) noexcept {
  out.seq = seq_++;
  out.t_tick_ns = t_tick_ns;
  out.count = 0;
  out.readings = out.own_arm = out.fixture = out.nothing_in_range = out.too_close = 0;
  out.spot_faults = out.unmapped = out.overflow = out.no_pose = out.camera_points = 0;
}

void SensingStage::process(const ir::IrBoardsRx& rx,
                           const std::array<control::JointVec, control::kArms>& q_meas,
                           const std::array<control::ArmKinematics, control::kArms>& arms,
                           std::int64_t t_tick_ns, ObstacleSet& out) noexcept {
  // T_DH,i^R of eq. (5.23) for every link of both arms, at the measured pose (the robot model
  // carries T_w^R as each arm's base transform, so these frames are already in the world).
  LinkFrames T{};
  for (int a = 0; a < control::kArms; ++a) {
    (void)control::compute_link_frames(model_.arms[static_cast<std::size_t>(a)],
                                       q_meas[static_cast<std::size_t>(a)],
                                       T[static_cast<std::size_t>(a)]);
  }
  process(rx, T, arms, t_tick_ns, out);
}

void SensingStage::process(const ir::IrBoardsRx& rx, const LinkFrames& T,
                           const std::array<control::ArmKinematics, control::kArms>& arms,
                           std::int64_t t_tick_ns, ObstacleSet& out) noexcept {
  start_set(t_tick_ns, out);
  process_range(rx, 0, rx.readings(), T, arms, out);
}

void SensingStage::process_range(const ir::IrBoardsRx& rx, int first, int last, const LinkFrames& T,
                                 const std::array<control::ArmKinematics, control::kArms>& arms,
                                 ObstacleSet& out) noexcept {
  for (int i = first; i < last; ++i) {
    const ir::TimedReading& tr = rx.reading(i);
    ++out.readings;
    const SpotRef ref = map_[tr.board][tr.r.spot & 15];
    if (ref.arm < 0) {
      ++out.unmapped;
      continue;
    }
    double d_m = 0.0;
    if (tr.r.has_distance()) {
      d_m = tr.r.distance * 1e-3;
    } else if (tr.r.distance == ir::kTooClose) {
      d_m = ir::kRangeMinMm * 1e-3;
      ++out.too_close;
    } else if (tr.r.distance == ir::kNothingInRange) {
      ++out.nothing_in_range;
      continue;
    } else {
      ++out.spot_faults;
      continue;
    }
    const auto a = static_cast<std::size_t>(ref.arm);
    const control::SpotModel& spot = model_.arms[a].spots[static_cast<std::size_t>(ref.spot)];
    const Eigen::Isometry3d& T_link = T[a][static_cast<std::size_t>(spot.link)];
    // eqs. (5.22)-(5.23): p_k = [0 0 d_k 1]^T, r_o = T_w^R T_DH,i^R T_k^DH,i p_k.
    const control::Vec3 r_o = control::reconstruct_obstacle(
        Eigen::Matrix4d::Identity(), T_link.matrix(), spot.T_link_spot.matrix(), d_m);
    // A "too close" reading puts the obstacle anywhere on the first 8 cm of the beam: it is
    // explained when a known body blocks that stretch (classify_beam); otherwise the obstacle
    // is taken at 8 cm, as a measured reading.
    const control::PointVerdict v =
        tr.r.distance == ir::kTooClose
            ? control::classify_beam(T_link * spot.T_link_spot.translation(), r_o, ref.arm, arms,
                                     cell_, tolerance_m_)
            : control::classify_point(r_o, arms, cell_, tolerance_m_);
    if (v == control::PointVerdict::kOwnArm) {
      ++out.own_arm;
      continue;
    }
    if (v == control::PointVerdict::kFixture) {
      ++out.fixture;
      continue;
    }
    if (out.count == kMaxObstaclePoints) {
      ++out.overflow;
      continue;
    }
    out.points[static_cast<std::size_t>(out.count++)] =
        ObstaclePoint{r_o,
                      tr.t_rx_ns,
                      tr.board,
                      tr.r.spot,
                      static_cast<std::uint8_t>(ref.arm),
                      ObstacleSource::kIrSpot};
  }
}

}  // namespace tcss::firmware

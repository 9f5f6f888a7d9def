#include "firmware/sensor_path.hpp"

#include "control/kinematics.hpp"

namespace tcss::firmware {

namespace ir = drivers::ir_board;
using drivers::LinkState;

SensorPath::SensorPath(const SensingConfig& cfg)
    : model_(cfg.robot),
      stage_(model_, cfg.cell, cfg.filter_tolerance_m),
      rx_(stage_.spots_per_board(), cfg.board_timeouts),
      camera_max_age_ns_(cfg.camera_max_age_ns) {
  for (int a = 0; a < control::kArms; ++a) {
    const auto& arm = model_.arms[static_cast<std::size_t>(a)];
    for (int k = 0; k < arm.spot_count; ++k) {
      board_arms_[static_cast<std::size_t>(arm.spots[static_cast<std::size_t>(k)].board)] |=
          static_cast<std::uint8_t>(1u << a);
    }
    q_[static_cast<std::size_t>(a)].setZero();
    qdot_[static_cast<std::size_t>(a)].setZero();
  }
  arm_state_.fill(LinkState::kWaitFirstFrame);
}

bool SensorPath::on_frame(const hal::CanFrame& f) noexcept {
  return rx_.on_frame(f);
}

namespace {
/// Orders link states by severity for the per-arm summary.
int severity(LinkState s) noexcept {
  switch (s) {
    case LinkState::kOperational:
      return 0;
    case LinkState::kWaitFirstFrame:
      return 1;
    case LinkState::kStale:
      return 2;
    case LinkState::kLost:
      return 3;
  }
  return 3;
}
}  // namespace

void SensorPath::run(std::int64_t t_due_ns, const drivers::JointStreamRx& feedback) noexcept {
  if (!started_) {
    // Every configured board is expected to talk from the first tick on (docs/safety.md).
    rx_.start(t_due_ns);
    started_ = true;
  }
  rx_.update(t_due_ns);
  for (int a = 0; a < control::kArms; ++a) {
    LinkState worst = LinkState::kOperational;
    bool any = false;
    for (int b = 0; b < ir::kMaxBoards; ++b) {
      if ((board_arms_[static_cast<std::size_t>(b)] & (1u << a)) == 0) continue;
      const LinkState s = rx_.state(b);
      if (!any || severity(s) > severity(worst)) worst = s;
      any = true;
    }
    arm_state_[static_cast<std::size_t>(a)] = any ? worst : LinkState::kOperational;
  }
  // The measured poses: the axes computer's feedback of each arm, with its receive times.
  record_poses(feedback);
  have_pose_ = poses_[0] > 0 && poses_[1] > 0;
  pose_groups_ = 0;
  if (have_pose_) {
    // Each reading at the pose of its arrival (the boards measured it then), both arms, for
    // eq. (5.23) and the known-obstacle filter. Readings arrive in order, so those sharing a
    // pose form runs; each run is placed with one kinematics pass per arm that changed.
    stage_.start_set(t_due_ns, set_);
    const int n = rx_.readings();
    int first = 0;
    std::array<std::uint64_t, control::kArms> at{};
    if (n > 0) {
      at[0] = pose_at(0, rx_.reading(0).t_rx_ns);
      at[1] = pose_at(1, rx_.reading(0).t_rx_ns);
    }
    while (first < n) {
      const std::uint64_t p0 = at[0];
      const std::uint64_t p1 = at[1];
      int last = first + 1;
      for (; last < n; ++last) {
        const std::int64_t tl = rx_.reading(last).t_rx_ns;
        at[0] = next_pose(0, p0, tl);
        at[1] = next_pose(1, p1, tl);
        if (at[0] != p0 || at[1] != p1) break;
      }
      place_arm(0, p0);
      place_arm(1, p1);
      stage_.process_range(rx_, first, last, frames_, kin_, set_);
      ++pose_groups_;
      first = last;
    }
    // Between ticks the kinematics show the newest measured pose (arm_kinematics()).
    place_arm(0, poses_[0] - 1);
    place_arm(1, poses_[1] - 1);
  } else {
    // Without a measured pose no reading can be placed in the world (eq. 5.23).
    const std::uint16_t n = static_cast<std::uint16_t>(rx_.readings());
    stage_.start_set(t_due_ns, set_);
    set_.no_pose = n;
  }
  add_camera_points(t_due_ns);
  rx_.clear_tick();
}

void SensorPath::record_poses(const drivers::JointStreamRx& feedback) noexcept {
  for (int a = 0; a < control::kArms; ++a) {
    const auto ua = static_cast<std::size_t>(a);
    auto push = [&](std::int64_t t, const drivers::JointSample& s) {
      history_[ua][static_cast<std::size_t>(poses_[ua] % kPoseHistory)] = TimedPose{t, s};
      ++poses_[ua];
    };
    const int n = feedback.pending(a);
    for (int i = 0; i < n; ++i)
      push(feedback.sample_t_rx_ns(a, i), feedback.sample(a, i));
    // Samples beyond the per-tick queue: the newest still counts (the ones between it and the
    // last queued are not kept). A path started after the stream: its newest sample.
    if (feedback.has_latest(a) && (feedback.overflowed(a) || poses_[ua] == 0)) {
      push(feedback.latest_t_rx_ns(a), feedback.latest(a));
    }
  }
}

std::uint64_t SensorPath::pose_at(int arm, std::int64_t t_ns) const noexcept {
  const auto ua = static_cast<std::size_t>(arm);
  const std::uint64_t end = poses_[ua];
  const std::uint64_t begin = end > kPoseHistory ? end - kPoseHistory : 0;
  for (std::uint64_t i = end; i > begin + 1; --i) {
    if (history_[ua][static_cast<std::size_t>((i - 1) % kPoseHistory)].t_rx_ns <= t_ns) {
      return i - 1;
    }
  }
  return begin;  // the oldest kept (also when it was received after t_ns)
}

std::uint64_t SensorPath::next_pose(int arm, std::uint64_t from, std::int64_t t_ns) const noexcept {
  const auto ua = static_cast<std::size_t>(arm);
  const auto t_of = [&](std::uint64_t i) {
    return history_[ua][static_cast<std::size_t>(i % kPoseHistory)].t_rx_ns;
  };
  // Readings come in order: the pose of the next one is `from` or a later one. One that came
  // out of order (another interface's clock in a log) gets the full search.
  if (t_of(from) > t_ns) return pose_at(arm, t_ns);
  std::uint64_t i = from;
  while (i + 1 < poses_[ua] && t_of(i + 1) <= t_ns)
    ++i;
  return i;
}

void SensorPath::place_arm(int arm, std::uint64_t idx) noexcept {
  const auto ua = static_cast<std::size_t>(arm);
  if (have_placed_[ua] && placed_[ua] == idx) return;
  const drivers::JointSample& s = history_[ua][static_cast<std::size_t>(idx % kPoseHistory)].s;
  for (int j = 0; j < control::kJoints; ++j) {
    q_[ua](j) = s.q_rad(j);
    qdot_[ua](j) = s.qdot_rad_s(j);
  }
  // One pass over the arm's joints gives its link segments (for the known-obstacle filter) and
  // its link frames (for placing the spots); nothing here reads Jacobians.
  if (control::compute_arm_kinematics(model_.arms[ua], q_[ua], qdot_[ua], kin_[ua],
                                      control::KinematicsParts::kGeometry,
                                      &frames_[ua]) == control::KinematicsStatus::kNonFiniteInput) {
    (void)control::compute_link_frames(model_.arms[ua], q_[ua], frames_[ua]);
  }
  placed_[ua] = idx;
  have_placed_[ua] = true;
}

void SensorPath::add_camera_points(std::int64_t t_due_ns) noexcept {
  // Frames are assigned to ticks by their sample time, like bus frames.
  for (int n = 0; n < 8; ++n) {
    const SkeletonFrame* f = camera_.front();
    if (f == nullptr || f->t_sample_ns > t_due_ns) break;
    camera_latest_ = *f;
    have_camera_ = true;
    camera_.pop();
  }
  if (!have_camera_ || camera_latest_.health != 0) return;
  if (t_due_ns - camera_latest_.t_sample_ns > camera_max_age_ns_) return;
  // Skeleton joints are people by construction: no known-obstacle filtering (a hand on the arm
  // must not be explained away by the arm's capsule).
  for (int i = 0; i < camera_latest_.count && i < kMaxSkeletonPoints; ++i) {
    if (set_.count == kMaxObstaclePoints) {
      ++set_.overflow;
      continue;
    }
    const auto& p = camera_latest_.points_world_m[static_cast<std::size_t>(i)];
    set_.points[static_cast<std::size_t>(set_.count++)] =
        ObstaclePoint{control::Vec3(p[0], p[1], p[2]),
                      camera_latest_.t_sample_ns,
                      camera_latest_.camera,
                      static_cast<std::uint8_t>(i),
                      0,
                      ObstacleSource::kDepthCamera};
    ++set_.camera_points;
  }
}

void SensorPath::board_errors(BusCounters& bus) const noexcept {
  bus.crc_errors = bus.counter_errors = bus.invalid = 0;
  for (int i = 0; i < ir::kMaxBoards; ++i) {
    const ir::BoardCounters& bc = rx_.counters(i);
    bus.crc_errors += bc.crc_errors;
    bus.counter_errors += bc.counter_errors;
    bus.invalid += bc.bad_length + bc.out_of_range + bc.unknown_spot;
  }
}

void SensorPath::fill_record(SensingRecord& out) const noexcept {
  out.enabled = true;
  out.obstacle_points = static_cast<std::uint16_t>(set_.count);
  out.readings = set_.readings;
  out.own_arm = set_.own_arm;
  out.fixture = set_.fixture;
  out.camera_points = set_.camera_points;
  out.no_pose = set_.no_pose;
  for (int b = 0; b < ir::kMaxBoards; ++b) {
    BoardRecord& r = out.boards[static_cast<std::size_t>(b)];
    r.configured = rx_.configured(b);
    if (!r.configured) continue;
    const ir::BoardCounters& c = rx_.counters(b);
    r.readings = static_cast<std::uint32_t>(c.readings);
    r.errors = static_cast<std::uint32_t>(c.crc_errors + c.counter_errors + c.out_of_range +
                                          c.bad_length + c.unknown_spot);
    r.frames_lost = static_cast<std::uint32_t>(c.frames_lost);
    r.state = static_cast<std::uint8_t>(rx_.state(b));
  }
}

}  // namespace tcss::firmware

// The sensor path wired into the firmware cycle (firmware/sensor_path.hpp), on the fake clock:
// board staleness and its supervision (docs/safety.md, "Sensor boards"), an empty cell over a
// whole run, and the depth-camera skeleton source.
#include "firmware/sensor_path.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "drivers/axes/axes_link.hpp"
#include "sensing_rig.hpp"

namespace {

using tcss::drivers::LinkState;
using tcss::firmware::CycleRecord;
using tcss::firmware::ObstacleSource;
using tcss::firmware::Reaction;
using tcss::test::SensingRig;
constexpr int kLeft = 0;
constexpr int kRight = 1;
constexpr int kBoardOnLeftArm = 1;  // config/robot/yumi.toml: boards 0, 1 left; 2, 3 right

TEST(SensorPath, GivenAllBoardsTalkingThenNoArmIsFlagged) {
  auto r = std::make_unique<SensingRig>();
  for (int i = 0; i < 300; ++i) {
    const CycleRecord rec = r->step();
    ASSERT_FALSE(rec.sensing.force_max_danger[kLeft]) << "tick " << i;
    ASSERT_FALSE(rec.sensing.force_max_danger[kRight]) << "tick " << i;
  }
  const CycleRecord& rec = r->rig.cycle.last_record();
  EXPECT_TRUE(rec.sensing.enabled);
  for (int b = 0; b < 4; ++b) {
    EXPECT_TRUE(rec.sensing.boards[b].configured);
    EXPECT_GT(rec.sensing.boards[b].readings, 50u) << "board " << b;
    EXPECT_EQ(rec.sensing.boards[b].errors, 0u);
    EXPECT_EQ(rec.sensing.boards[b].state, static_cast<std::uint8_t>(LinkState::kOperational));
  }
  EXPECT_FALSE(rec.sensing.boards[4].configured);
  EXPECT_EQ(rec.bus[0].unknown_id, 0u);  // every sensor-bus frame was a board's
  EXPECT_EQ(rec.faults, 0u);
}

TEST(SensorPath, GivenABoardFallsSilentThenItsArmIsAtMaxDangerThenHeld) {
  auto r = std::make_unique<SensingRig>();
  for (int i = 0; i < 100; ++i)
    r->step();
  const std::int64_t t_silent = r->rig.clock.now_ns();
  r->boards->silence_board(kBoardOnLeftArm, t_silent, t_silent + 3'000'000'000LL);
  int ticks_to_danger = -1;
  int ticks_to_hold = -1;
  for (int i = 1; i <= 400; ++i) {
    const CycleRecord rec = r->step();
    // The other arm is never affected: its set points keep flowing.
    ASSERT_FALSE(rec.sensing.force_max_danger[kRight]) << "tick " << i;
    ASSERT_EQ(rec.reaction[kRight], Reaction::kPassThrough) << "tick " << i;
    if (ticks_to_danger < 0 && rec.sensing.force_max_danger[kLeft]) ticks_to_danger = i;
    if (ticks_to_hold < 0 && rec.reaction[kLeft] == Reaction::kHold) ticks_to_hold = i;
    if (ticks_to_hold < 0) {
      ASSERT_EQ(rec.faults & tcss::firmware::kFaultSensorLost, 0u);
    }
  }
  // Stale within 3 status periods (120 ms = 30 ticks) of the board's last frame, plus the one
  // 40 ms period the last status frame may have preceded the silence by.
  ASSERT_GT(ticks_to_danger, 0);
  EXPECT_LE(ticks_to_danger, 30 + 10 + 1);
  EXPECT_GE(ticks_to_danger, 20);
  // Lost (1 s) → the left arm held, fault sensor_lost latched.
  ASSERT_GT(ticks_to_hold, 0);
  EXPECT_GE(ticks_to_hold, 240);
  EXPECT_LE(ticks_to_hold, 250 + 10 + 1);
  const CycleRecord& rec = r->rig.cycle.last_record();
  EXPECT_NE(rec.faults & tcss::firmware::kFaultSensorLost, 0u);
  EXPECT_EQ(rec.sensing.boards[kBoardOnLeftArm].state, static_cast<std::uint8_t>(LinkState::kLost));
  // The board comes back: the hold stays latched (docs/safety.md), the arm stays flagged.
  for (int i = 0; i < 600; ++i)
    r->step();
  EXPECT_GT(r->rig.cycle.last_record().sensing.boards[kBoardOnLeftArm].readings, 0u);
  EXPECT_EQ(r->rig.cycle.last_record().reaction[kLeft], Reaction::kHold);
  EXPECT_EQ(r->rig.cycle.last_record().reaction[kRight], Reaction::kPassThrough);
  EXPECT_TRUE(r->rig.cycle.supervisor().sensor_hold(kLeft));
  EXPECT_FALSE(r->rig.cycle.supervisor().sensor_hold(kRight));
}

TEST(SensorPath, GivenAShortSilenceThenMaxDangerClearsWhenTheBoardIsBack) {
  auto r = std::make_unique<SensingRig>();
  for (int i = 0; i < 100; ++i)
    r->step();
  const std::int64_t t_silent = r->rig.clock.now_ns();
  r->boards->silence_board(kBoardOnLeftArm, t_silent, t_silent + 300'000'000LL);
  bool flagged = false;
  int back_at = -1;
  for (int i = 1; i <= 200; ++i) {
    const CycleRecord rec = r->step();
    ASSERT_EQ(rec.reaction[kLeft], Reaction::kPassThrough) << "tick " << i;
    if (rec.sensing.force_max_danger[kLeft]) flagged = true;
    if (flagged && back_at < 0 && !rec.sensing.force_max_danger[kLeft]) back_at = i;
  }
  EXPECT_TRUE(flagged);
  // Back within one status period (10 ticks) after the 300 ms silence (75 ticks) ends.
  EXPECT_GE(back_at, 75);
  EXPECT_LE(back_at, 75 + 10 + 1);
  EXPECT_EQ(r->rig.cycle.last_record().faults, 0u);
}

TEST(SensorPath, GivenAnEmptyCellThenNoObstaclePointReachesTheControlTaskOverAWholeRun) {
  auto r = std::make_unique<SensingRig>();
  std::uint64_t readings = 0, fixture = 0, own = 0;
  for (int i = 0; i < 2500; ++i) {  // 10 s: the whole streamed trajectory and the hold after
    const CycleRecord rec = r->step();
    ASSERT_EQ(r->rig.cycle.obstacles().count, 0) << "tick " << i;
    ASSERT_EQ(rec.sensing.obstacle_points, 0u);
    readings += rec.sensing.readings;
    fixture += rec.sensing.fixture;
    own += rec.sensing.own_arm;
  }
  EXPECT_GT(readings, 4000u);  // 48 spots at about 26 Hz, 10 s
  EXPECT_GT(fixture, 100u);    // beams hit the bench, and the filter explained them
  EXPECT_EQ(r->rig.cycle.last_record().faults, 0u);
  std::printf("empty cell through the cycle: %llu readings, %llu on the bench, %llu on the arms\n",
              static_cast<unsigned long long>(readings), static_cast<unsigned long long>(fixture),
              static_cast<unsigned long long>(own));
}

TEST(SensorPath, GivenAPersonThenTheirPointsReachTheControlTask) {
  auto r = std::make_unique<SensingRig>();
  r->people.people.push_back({});
  r->people.people.back().path.push_back({0.0, Eigen::Vector2d(0.55, 0.15)});
  int points = 0;
  for (int i = 0; i < 500; ++i) {
    r->step();
    points += r->rig.cycle.obstacles().count;
    for (int k = 0; k < r->rig.cycle.obstacles().count; ++k)
      ASSERT_EQ(r->rig.cycle.obstacles().points[k].source, ObstacleSource::kIrSpot);
  }
  EXPECT_GT(points, 20);
}

TEST(SensorPath, DepthCameraSkeletonPointsReachTheObstacleSet) {
  auto r = std::make_unique<SensingRig>();
  for (int i = 0; i < 50; ++i)
    r->step();
  tcss::firmware::SkeletonFrame f;
  f.seq = 1;
  f.camera = 0;
  f.count = 3;
  f.points_world_m[0] = {0.6, 0.2, 1.6};  // head
  f.points_world_m[1] = {0.6, 0.2, 1.3};  // neck
  f.points_world_m[2] = {0.5, 0.0, 1.0};  // right hand, reaching in
  f.t_sample_ns = r->rig.clock.now_ns();
  f.t_publish_ns = f.t_sample_ns;
  ASSERT_TRUE(r->rig.cycle.sensing()->push_skeleton_from_non_rt(f));
  r->step();
  const auto& set = r->rig.cycle.obstacles();
  ASSERT_EQ(set.camera_points, 3u);
  EXPECT_EQ(set.t_tick_ns, r->rig.cycle.last_record().t_due_ns);
  EXPECT_GE(set.t_publish_ns, r->rig.cycle.last_record().t_wake_ns);
  int found = 0;
  for (int k = 0; k < set.count; ++k) {
    if (set.points[k].source != ObstacleSource::kDepthCamera) continue;
    const auto& p = f.points_world_m[set.points[k].spot];
    EXPECT_NEAR((set.points[k].r_o_m - tcss::control::Vec3(p[0], p[1], p[2])).norm(), 0.0, 1e-12);
    EXPECT_EQ(set.points[k].t_rx_ns, f.t_sample_ns);
    ++found;
  }
  EXPECT_EQ(found, 3);
  EXPECT_EQ(r->rig.cycle.last_record().sensing.camera_points, 3u);
  // No newer frame: after the 100 ms age limit the skeleton is no longer used.
  for (int i = 0; i < 30; ++i)
    r->step();
  EXPECT_EQ(r->rig.cycle.obstacles().camera_points, 0u);
  // A frame sampled after the tick waits for a later tick (inputs by timestamp).
  f.t_sample_ns = r->rig.clock.now_ns() + 50'000'000;
  ASSERT_TRUE(r->rig.cycle.sensing()->push_skeleton_from_non_rt(f));
  r->step();
  EXPECT_EQ(r->rig.cycle.obstacles().camera_points, 0u);
  for (int i = 0; i < 14; ++i)
    r->step();
  EXPECT_EQ(r->rig.cycle.obstacles().camera_points, 3u);
}

// Each reading is placed with the pose measured when it arrived. The boards measure the walls
// of a room around the robot (walls the firmware does not know of, so every hit is a point)
// for 60 ms at pose A, then the left arm swings 0.3 rad and they measure 60 ms at pose B. The
// feedback of each pose arrives before the readings taken at it. One tick takes all of it, as
// after a stall: every point lies on a wall. Placed with the newest pose, the readings taken at
// A lie up to tens of centimetres off it.
TEST(SensorPath, GivenReadingsFromTwoPosesInOneTickThenEachIsPlacedWithThePoseOfItsArrival) {
  using namespace tcss;
  control::RobotModel model;
  control::WorkCellConfig cell;
  firmware::SensorPath path(test::default_sensing_config(model, cell));
  sim::WorldState world{};
  sim::add_cell_fixtures(cell, world);
  // The room: walls 0.6 m from the robot on four sides and a ceiling 0.9 m up.
  const auto wall = [&](const sim::Vec3& c, const sim::Vec3& half) {
    sim::Box b;
    b.T_world_box.translation() = c;
    b.half_extents_m = half;
    world.boxes[static_cast<std::size_t>(world.box_count++)] = b;
  };
  wall({0.65, 0.0, 0.5}, {0.05, 1.0, 1.0});
  wall({-0.65, 0.0, 0.5}, {0.05, 1.0, 1.0});
  wall({0.0, 0.65, 0.5}, {1.0, 0.05, 1.0});
  wall({0.0, -0.65, 0.5}, {1.0, 0.05, 1.0});
  wall({0.0, 0.0, 0.95}, {1.0, 1.0, 0.05});
  const int first_wall = world.box_count - 5;
  const auto wall_distance = [&](const control::Vec3& p) {
    double d = 1e9;
    for (int i = first_wall; i < world.box_count; ++i) {
      const sim::Box& b = world.boxes[static_cast<std::size_t>(i)];
      const sim::Vec3 l = b.T_world_box.inverse() * p;
      const sim::Vec3 out = (l.cwiseAbs() - b.half_extents_m).cwiseMax(0.0);
      const double inside = (l.cwiseAbs() - b.half_extents_m).maxCoeff();
      d = std::min(d, out.norm() > 0 ? out.norm() : std::abs(inside));
    }
    return d;
  };
  sim::SpotModelParams params;
  params.sigma_base_mm = 0.0;  // exact readings: 1 mm quantisation only
  params.sigma_rel = 0.0;
  sim::SimulatedBoards boards(model, params, 3);
  boards.set_measuring(true);
  hal::FakeClock clock{1'000'000'000};
  hal::MemoryCanHub hub{"sensor", clock};
  hal::MemoryCanBus* boards_bus = hub.attach();
  hal::MemoryCanBus* fw_bus = hub.attach();
  drivers::axes::AxesLink axes;
  std::array<std::uint8_t, 2> counter{0, 0};
  const auto feedback = [&](const std::array<control::JointVec, 2>& q) {
    for (int a = 0; a < 2; ++a) {
      double qq[7], qd[7] = {0, 0, 0, 0, 0, 0, 0};
      for (int j = 0; j < 7; ++j)
        qq[j] = q[static_cast<std::size_t>(a)](j);
      drivers::JointSample js;
      ASSERT_EQ(drivers::make_joint_sample(qq, qd, 0, 0, js), drivers::CodecStatus::kOk);
      js.counter = counter[static_cast<std::size_t>(a)]++;
      hal::CanFrame f;
      ASSERT_EQ(
          drivers::encode_joint_frame(
              a == 0 ? drivers::axes::kFeedbackLeftId : drivers::axes::kFeedbackRightId,
              a == 0 ? drivers::axes::kFeedbackLeftDataId : drivers::axes::kFeedbackRightDataId, js,
              f),
          drivers::CodecStatus::kOk);
      f.t_rx_ns = clock.now_ns();
      ASSERT_TRUE(axes.on_frame(f));
    }
  };
  std::array<control::JointVec, 2> pose_a{};
  pose_a[0] << 0.0, -1.0, -1.2, 0.4, 0.0, 0.6, 0.0;
  pose_a[1] << 0.0, -1.0, 1.2, 0.4, 0.0, 0.6, 0.0;
  std::array<control::JointVec, 2> pose_b = pose_a;
  pose_b[0](0) += 0.3;
  pose_b[0](1) += 0.3;
  const auto measure = [&](const std::array<control::JointVec, 2>& q, std::int64_t from_ns) {
    for (std::int64_t t = from_ns; t < from_ns + 60'000'000; t += 2'000'000) {
      clock.set_ns(t);
      (void)boards.step(t, q, world, *boards_bus);
    }
  };
  const std::int64_t t0 = clock.now_ns();
  feedback(pose_a);
  measure(pose_a, t0 + 1'000'000);
  clock.set_ns(t0 + 61'000'000);
  feedback(pose_b);
  measure(pose_b, t0 + 62'000'000);
  hal::CanFrame f;
  while (fw_bus->try_receive(f) == hal::IoResult::kOk)
    (void)path.on_frame(f);
  path.run(t0 + 124'000'000, axes.feedback());
  const firmware::ObstacleSet& set = path.obstacles();
  int at_a = 0, at_b = 0;
  double worst = 0.0;
  for (int i = 0; i < set.count; ++i) {
    const auto& p = set.points[static_cast<std::size_t>(i)];
    (p.t_rx_ns < t0 + 61'000'000 ? at_a : at_b) += p.arm == 0 ? 1 : 0;
    worst = std::max(worst, wall_distance(p.r_o_m));
  }
  EXPECT_GE(path.pose_groups(), 2);
  EXPECT_GT(at_a, 5);  // the left arm's spots saw the walls at both poses
  EXPECT_GT(at_b, 5);
  EXPECT_LT(worst, 0.003) << set.count << " points";
  std::printf(
      "two poses in one tick: %d points (%d and %d of the left arm at A and B), %d pose "
      "groups, worst %.1f mm off a wall\n",
      set.count, at_a, at_b, path.pose_groups(), worst * 1e3);
}

TEST(SensorPath, WithoutSensingAttachedTheSensorBusIsUnknownAndNothingIsSupervised) {
  auto rig = std::make_unique<tcss::test::LockstepRig>();
  for (int i = 0; i < 400; ++i)
    rig->step();
  EXPECT_EQ(rig->cycle.sensing(), nullptr);
  EXPECT_EQ(rig->cycle.obstacles().count, 0);
  EXPECT_FALSE(rig->cycle.last_record().sensing.enabled);
  EXPECT_EQ(rig->cycle.last_record().faults, 0u);
}

}  // namespace

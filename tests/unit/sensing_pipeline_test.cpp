// The sensing path end to end in one process: simulated boards cast their beams at the
// robot's moving pose, frames travel over an in-memory sensor bus, the firmware's board
// receiver and sensing stage reconstruct and filter obstacle points.
//   - an empty cell (only the table the robot stands on): zero points reach the control law
//     over a whole run, although many beams hit the table and the arms;
//   - a person standing at a known place: every point lies within 2 cm of the person's surface.
#include "firmware/sensing.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "alloc_counter.hpp"
#include "control/kinematics.hpp"
#include "hal/memory_can_bus.hpp"
#include "sim/emulated_main_computer.hpp"
#include "sim/people.hpp"
#include "sim/simulated_boards.hpp"

namespace {

using namespace tcss;

struct Pipeline {
  control::RobotModel model;
  hal::FakeClock clock{0};
  hal::MemoryCanHub hub{"sensor", clock};
  hal::MemoryCanBus* boards_bus = hub.attach();
  hal::MemoryCanBus* fw_bus = hub.attach();
  sim::WorldState world{};
  control::WorkCell cell{};
  std::unique_ptr<sim::SimulatedBoards> boards;
  std::unique_ptr<firmware::SensingStage> sensing;
  std::unique_ptr<drivers::ir_board::IrBoardsRx> rx;
  sim::EmulatedMainComputer mc{sim::default_trajectory()};
  sim::PeopleScript people;  ///< moves world.people when not empty
  std::uint64_t points = 0, own = 0, fixture = 0, readings = 0, nothing = 0;
  double worst_person_distance = 0.0;

  Pipeline() {
    const auto r = control::load_robot_model_file(
        std::string(TCSS_SOURCE_DIR) + "/config/robot/yumi.toml", model);
    EXPECT_TRUE(r.ok()) << r.message();
    // The table the robot stands on: top at z = 0, 1.2 m deep, 1.6 m wide.
    sim::Box table;
    table.T_world_box.translation() = sim::Vec3(0.3, 0.0, -0.02);
    table.half_extents_m = sim::Vec3(0.6, 0.8, 0.02);
    world.boxes[0] = table;
    world.box_count = 1;
    cell.boxes[0].T_world_box = table.T_world_box;
    cell.boxes[0].half_extents_m = table.half_extents_m;
    cell.box_count = 1;
    boards = std::make_unique<sim::SimulatedBoards>(model, sim::SpotModelParams{}, 1234);
    sensing = std::make_unique<firmware::SensingStage>(model, cell);
    rx = std::make_unique<drivers::ir_board::IrBoardsRx>(sensing->spots_per_board());
    rx->start(0);
  }

  void run(int ticks) {
    firmware::ObstacleSet set;
    for (int k = 0; k < ticks; ++k) {
      const std::int64_t t = static_cast<std::int64_t>(k) * 4'000'000;
      clock.set_ns(t);
      std::array<control::JointVec, 2> q{};
      std::array<control::JointVec, 2> qd{};
      for (int a = 0; a < 2; ++a) {
        double qq[7], qqd[7];
        mc.reference(a, k * 0.004, qq, qqd);
        for (int j = 0; j < 7; ++j)
          q[a](j) = qq[j];
        qd[a].setZero();
      }
      if (!people.people.empty()) people.world_at(k * 0.004, world);
      boards->step(t, q, world, *boards_bus);
      hal::CanFrame f;
      while (fw_bus->try_receive(f) == hal::IoResult::kOk)
        rx->on_frame(f);
      rx->update(t);
      std::array<control::ArmKinematics, 2> arms{};
      (void)control::compute_robot_kinematics(model, q, qd, arms);
      sensing->process(*rx, q, arms, t, set);
      rx->clear_tick();
      readings += set.readings;
      own += set.own_arm;
      fixture += set.fixture;
      nothing += set.nothing_in_range;
      points += static_cast<std::uint64_t>(set.count);
      for (int i = 0; i < set.count; ++i) {
        double d = 1e9;
        for (int p = 0; p < world.person_count; ++p) {
          for (int c = 0; c < world.people[p].part_count; ++c) {
            d = std::min(
                d, sim::point_capsule_distance(set.points[i].r_o_m, world.people[p].parts[c]));
          }
        }
        worst_person_distance = std::max(worst_person_distance, std::abs(d));
      }
      for (int b = 0; b < 4; ++b)
        EXPECT_NE(rx->state(b), drivers::LinkState::kStale) << "tick " << k;
    }
  }
};

TEST(SensingPipeline, GivenAnEmptyCellThenNoObstaclePointReachesTheControlLaw) {
  Pipeline p;
  p.run(2500);                   // 10 s of the streamed trajectory
  EXPECT_GT(p.readings, 4000u);  // 48 spots at ~26 Hz
  EXPECT_GT(p.fixture, 100u);    // beams did hit the table...
  EXPECT_EQ(p.points, 0u);       // ...and the filter explained every one of them
  std::printf("empty cell: %llu readings, %llu on the table, %llu on the arms, %llu nothing\n",
              static_cast<unsigned long long>(p.readings),
              static_cast<unsigned long long>(p.fixture), static_cast<unsigned long long>(p.own),
              static_cast<unsigned long long>(p.nothing));
}

TEST(SensingPipeline, GivenAPersonStandingInFrontThenPointsLieOnThePerson) {
  Pipeline p;
  p.world.people[0] = sim::standing_person(sim::Vec3(0.55, 0.15, 0.0));
  p.world.person_count = 1;
  p.run(1250);
  EXPECT_GT(p.points, 20u);
  EXPECT_LE(p.worst_person_distance, 0.02);
  std::printf("person: %llu points, worst distance from the person's surface %.1f mm\n",
              static_cast<unsigned long long>(p.points), p.worst_person_distance * 1e3);
}

TEST(SensingPipeline, GivenAPersonWalkingTowardTheArmThenPointsLieOnTheirSurface) {
  // A person walks from 1.5 m in front of the robot to 0.45 m within 5 s, then stands: the
  // points follow them and stay within 2 cm of their (moving) surface.
  Pipeline p;
  sim::PersonScript walker;
  walker.path = {{0.0, Eigen::Vector2d(1.5, 0.1)}, {5.0, Eigen::Vector2d(0.45, 0.1)}};
  p.people.people.push_back(walker);
  p.world.person_count = 0;
  p.run(2000);
  EXPECT_GT(p.points, 50u);
  EXPECT_LE(p.worst_person_distance, 0.02);
  std::printf("walking person: %llu points, worst distance from the surface %.1f mm\n",
              static_cast<unsigned long long>(p.points), p.worst_person_distance * 1e3);
}

TEST(SensingPipeline, GivenAConeBeamThenAThinPoleOffTheAxisIsSeen) {
  // A 2 cm pole 45 cm in front of a spot, 2 cm beside its axis: the single ray misses it, the
  // 5-ray cone (half angle 4.3 degrees: 3.4 cm off axis at 45 cm) does not.
  control::RobotModel model;
  ASSERT_TRUE(control::load_robot_model_file(
                  std::string(TCSS_SOURCE_DIR) + "/config/robot/yumi.toml", model)
                  .ok());
  std::array<control::JointVec, 2> q{};
  q[0].setZero();
  q[1].setZero();
  std::array<std::array<Eigen::Isometry3d, control::kLinks>, 2> T{};
  (void)control::compute_link_frames(model.arms[0], q[0], T[0]);
  const auto& spot = model.arms[0].spots[0];
  const Eigen::Isometry3d W = T[0][static_cast<std::size_t>(spot.link)] * spot.T_link_spot;
  const sim::Vec3 centre = W.translation() + 0.45 * W.linear().col(2) + 0.034 * W.linear().col(0);
  sim::WorldState world;
  world.people[0].parts[0] =
      sim::Capsule{centre - 0.3 * W.linear().col(1), centre + 0.3 * W.linear().col(1), 0.01};
  world.people[0].part_count = 1;
  world.person_count = 1;
  hal::FakeClock clock{0};
  hal::MemoryCanHub hub{"sensor", clock};
  hal::MemoryCanBus* bus = hub.attach();
  for (const bool cone : {false, true}) {
    sim::SpotModelParams params;
    params.cone = cone;
    sim::SimulatedBoards boards(model, params, 5);
    for (int k = 0; k < 30; ++k)
      boards.step(k * 4'000'000LL, q, world, *bus);
    EXPECT_EQ(boards.truth(0, 0).hit, cone ? 1 : 0) << (cone ? "cone" : "ray");
    if (cone) {
      EXPECT_NEAR(boards.truth(0, 0).true_m, 0.45, 0.02);
    }
  }
}

// The arms start folded together in front of the body (the emulated IRC5's home pose), where
// spots of the right arm lie inside the capsules of the left arm's wrist, or at their surface.
// The boards measure at a pose a few milliseconds older or newer than the one the firmware
// filters with (bus latency, a late tick): as the right arm leaves, the verdict must not flip
// on a fraction of a millimetre at the left arm's surface and put a person there.
TEST(SensingPipeline, GivenTheArmsFoldedTogetherWhenTheBoardsPoseLagsThenTheCellStaysEmpty) {
  constexpr double kDeg = M_PI / 180.0;
  control::JointVec home_l;
  home_l << 0.0, -130.0, -135.0, 30.0, 0.0, 40.0, 0.0;
  home_l *= kDeg;
  control::JointVec home_r = home_l;
  home_r(2) = -home_r(2);
  // Directions of the right arm's departure: the one of the task run that first showed the
  // flip (rad/s), and seeded random ones of the same speed.
  std::vector<control::JointVec> dirs(1);
  dirs[0] << 0.2013, 0.5857, -1.2955, 0.0332, -0.5931, 0.0184, 0.2426;
  std::mt19937 rng(7);
  std::normal_distribution<double> g(0.0, 1.0);
  for (int i = 0; i < 11; ++i) {
    control::JointVec d;
    for (int j = 0; j < 7; ++j)
      d(j) = g(rng);
    dirs.push_back(d * (dirs[0].norm() / d.norm()));
  }
  std::uint64_t points = 0, readings = 0, near_left = 0;
  for (std::size_t di = 0; di < dirs.size(); ++di) {
    for (const double lag_s : {-0.004, 0.002, 0.004, 0.008}) {
      Pipeline p;
      firmware::ObstacleSet set;
      for (int k = 0; k < 100; ++k) {  // 0.4 s: out of the fold and away
        const double t_s = k * 0.004;
        const std::int64_t t = static_cast<std::int64_t>(k) * 4'000'000;
        p.clock.set_ns(t);
        std::array<control::JointVec, 2> q_boards{home_l, home_r + dirs[di] * (t_s - lag_s)};
        std::array<control::JointVec, 2> q_fw{home_l, home_r + dirs[di] * t_s};
        if (t_s < lag_s) q_boards[1] = home_r;  // still at rest when the boards measured
        std::array<control::JointVec, 2> qd{};
        qd[0].setZero();
        qd[1].setZero();
        p.boards->step(t, q_boards, p.world, *p.boards_bus);
        for (int sp = 0; sp < p.model.arms[1].spot_count; ++sp) {
          const auto& truth = p.boards->truth(1, sp);
          near_left += truth.hit == 3 && truth.true_m < 0.08 ? 1 : 0;
        }
        hal::CanFrame f;
        while (p.fw_bus->try_receive(f) == hal::IoResult::kOk)
          p.rx->on_frame(f);
        p.rx->update(t);
        std::array<control::ArmKinematics, 2> arms{};
        (void)control::compute_robot_kinematics(p.model, q_fw, qd, arms);
        p.sensing->process(*p.rx, q_fw, arms, t, set);
        p.rx->clear_tick();
        readings += set.readings;
        points += static_cast<std::uint64_t>(set.count);
        EXPECT_EQ(set.count, 0) << "direction " << di << ", lag " << lag_s * 1e3 << " ms, tick "
                                << k << ": board " << int(set.points[0].board) << " spot "
                                << int(set.points[0].spot);
      }
    }
  }
  EXPECT_GT(readings, 10000u);
  EXPECT_GT(near_left, 0u);  // right-arm spots did read an arm under 8 cm
  EXPECT_EQ(points, 0u);
  std::printf(
      "folded arms: %llu readings, %llu right-arm spot states reading an arm under 8 cm, "
      "%llu points\n",
      static_cast<unsigned long long>(readings), static_cast<unsigned long long>(near_left),
      static_cast<unsigned long long>(points));
}

TEST(SensingPipeline, TheSensingStageAllocatesNothing) {
  Pipeline p;
  p.world.people[0] = sim::standing_person(sim::Vec3(0.55, 0.15, 0.0));
  p.world.person_count = 1;
  p.run(10);
  const test::AllocCounter counter;
  p.run(200);
  EXPECT_EQ(counter.allocations(), 0);
}

}  // namespace

// Sensing for one tick: decode 48 sensor-board frames (96 spot readings), reconstruct each
// obstacle point from the arm pose (eqs. 5.22-5.23) and classify it against both arms' capsules
// and the work cell with libccd (known-obstacle filtering).
#include <benchmark/benchmark.h>

#include <memory>
#include <vector>

#include "control/kinematics.hpp"
#include "control/obstacle_filter.hpp"
#include "control/robot_model.hpp"
#include "control/sensor_geometry.hpp"
#include "drivers/ir_board/ir_boards_rx.hpp"

namespace {

using namespace tcss;

void BM_SensingTick96Spots(benchmark::State& state) {
  control::RobotModel model;
  if (!control::load_robot_model_file(std::string(TCSS_SOURCE_DIR) + "/config/robot/yumi.toml",
                                      model)
           .ok()) {
    state.SkipWithError("cannot load the robot model");
    return;
  }
  std::array<control::JointVec, 2> q{};
  std::array<control::JointVec, 2> qd{};
  q[0] << 0.0, -1.2, 0.8, 0.3, 0.0, 0.6, 0.0;
  q[1] << 0.0, -1.2, -0.8, 0.3, 0.0, 0.6, 0.0;
  qd[0].setZero();
  qd[1].setZero();
  std::array<control::ArmKinematics, 2> arms{};
  (void)control::compute_robot_kinematics(model, q, qd, arms);
  control::WorkCell cell{};
  cell.boxes[0].T_world_box.translation() = control::Vec3(0.45, 0, -0.05);
  cell.boxes[0].half_extents_m = control::Vec3(0.3, 0.6, 0.02);
  cell.box_count = 1;
  // 4 boards of 16 spots and 4 of 8: 96 spots; frames pre-encoded with rising counters.
  std::array<std::uint8_t, drivers::ir_board::kMaxBoards> spots{};
  for (int b = 0; b < 8; ++b)
    spots[static_cast<std::size_t>(b)] = 16;
  std::vector<hal::CanFrame> frames;
  std::uint8_t counter[8] = {};
  for (int n = 0; n < 48; ++n) {
    drivers::ir_board::ReadingFrame r;
    r.board = static_cast<std::uint8_t>(n % 8);
    r.counter = counter[r.board]++ & 15;
    r.count = 2;
    r.reading[0] = {static_cast<std::uint8_t>((n / 8) * 2), static_cast<std::uint16_t>(200 + n)};
    r.reading[1] = {static_cast<std::uint8_t>((n / 8) * 2 + 1),
                    static_cast<std::uint16_t>(300 + n)};
    hal::CanFrame f;
    (void)drivers::ir_board::encode_reading(r, f);
    frames.push_back(f);
  }
  std::array<std::array<Eigen::Isometry3d, control::kLinks>, 2> T{};
  for (int a = 0; a < 2; ++a)
    (void)control::compute_link_frames(model.arms[a], q[a], T[a]);
  int kept = 0;
  for (auto _ : state) {
    drivers::ir_board::IrBoardsRx rx(spots);  // fresh counters each tick: every frame valid
    for (const auto& f : frames)
      rx.on_frame(f);
    for (int i = 0; i < rx.readings(); ++i) {
      const auto& tr = rx.reading(i);
      const int arm = tr.board % 2;
      const auto& sp = model.arms[arm].spots[static_cast<std::size_t>(tr.r.spot % 24)];
      const Eigen::Matrix4d Tws = (T[arm][sp.link] * sp.T_link_spot).matrix();
      const control::Vec3 p = control::reconstruct_obstacle(
          Eigen::Matrix4d::Identity(), Eigen::Matrix4d::Identity(), Tws, tr.r.distance * 1e-3);
      kept += control::classify_point(p, arms, cell, control::kDefaultFilterToleranceM) ==
              control::PointVerdict::kUnknownObstacle;
    }
    benchmark::DoNotOptimize(kept);
  }
  state.counters["points"] = 96;
}
BENCHMARK(BM_SensingTick96Spots);

}  // namespace

#include "control/work_cell.hpp"
#include "drivers/axes/axes_link.hpp"
#include "firmware/sensor_path.hpp"

namespace {

// The sensing configuration of both SensorPath benchmarks: yumi.toml, the default cell.
tcss::firmware::SensingConfig sensing_config() {
  using namespace tcss;
  firmware::SensingConfig cfg;
  cfg.enabled = true;
  (void)control::load_robot_model_file(std::string(TCSS_SOURCE_DIR) + "/config/robot/yumi.toml",
                                       cfg.robot);
  control::WorkCellConfig cell;
  (void)control::load_work_cell_file(std::string(TCSS_SOURCE_DIR) + "/config/cell/default.toml",
                                     cell);
  cfg.cell = cell.cell;
  return cfg;
}

/// Reading frame i of a tick: boards 0..3 in turn, two readings of 400 mm each on consecutive
/// spots, the board's counter advanced, received at t_rx_ns.
tcss::hal::CanFrame reading_frame(int i, std::array<std::uint8_t, 4>& counter,
                                  std::int64_t t_rx_ns) {
  using namespace tcss;
  const int board = i % 4;
  drivers::ir_board::ReadingFrame r;
  r.board = static_cast<std::uint8_t>(board);
  r.counter = counter[static_cast<std::size_t>(board)]++ & 15;
  r.count = 2;
  const int spots = board % 2 == 0 ? 16 : 8;
  r.reading[0] = {static_cast<std::uint8_t>((2 * i) % spots), 400};
  r.reading[1] = {static_cast<std::uint8_t>((2 * i + 1) % spots), 400};
  hal::CanFrame f;
  (void)drivers::ir_board::encode_reading(r, f);
  f.t_rx_ns = t_rx_ns;
  return f;
}

tcss::drivers::JointStreamRx feedback_rx() {
  using namespace tcss::drivers;
  return JointStreamRx(axes::kFeedbackLeftId, axes::kFeedbackRightId, axes::kFeedbackLeftDataId,
                       axes::kFeedbackRightDataId);
}

// The firmware's sensing phase as the cycle runs it (firmware/sensor_path.hpp): N reading
// frames (2 readings each, every beam at 40 cm in front of its spot) handed to the receiver,
// then run(): link states, forward kinematics of both arms, reconstruction, filtering.
void BM_SensorPathTick(benchmark::State& state) {
  using namespace tcss;
  auto path = std::make_unique<firmware::SensorPath>(sensing_config());
  drivers::JointStreamRx fb = feedback_rx();
  for (int arm = 0; arm < 2; ++arm) {
    drivers::JointSample s;
    s.q_urad = {0, -500000, 0, 300000, 0, 400000, 0};
    hal::CanFrame f;
    (void)drivers::encode_joint_frame(
        arm == 0 ? drivers::axes::kFeedbackLeftId : drivers::axes::kFeedbackRightId,
        arm == 0 ? drivers::axes::kFeedbackLeftDataId : drivers::axes::kFeedbackRightDataId, s, f);
    (void)fb.on_frame(f);
  }
  const int frames = static_cast<int>(state.range(0));
  std::vector<hal::CanFrame> wire;
  std::array<std::uint8_t, 4> counter{};
  std::int64_t t = 0;
  for (auto _ : state) {
    state.PauseTiming();
    wire.clear();
    for (int i = 0; i < frames; ++i) {
      wire.push_back(reading_frame(i, counter, t));
    }
    state.ResumeTiming();
    for (const auto& f : wire)
      (void)path->on_frame(f);
    path->run(t, fb);
    benchmark::DoNotOptimize(path->obstacles().count);
    t += 4'000'000;
  }
  state.counters["readings"] = 2.0 * frames;
}
BENCHMARK(BM_SensorPathTick)->Arg(3)->Arg(24)->Arg(128);

// The worst case of placing readings at the pose of their arrival: a tick after a 256 ms stall
// takes 64 feedback samples per arm, each a different pose, and 128 reading frames that fall
// between them, so every run of readings has a pose of its own (2 x 64 kinematics passes).
void BM_SensorPathTickAfterStall(benchmark::State& state) {
  using namespace tcss;
  auto path = std::make_unique<firmware::SensorPath>(sensing_config());
  drivers::JointStreamRx fb = feedback_rx();
  constexpr int kPoses = drivers::JointStreamRx::kMaxPerTick;
  constexpr int kFrames = 128;
  std::vector<hal::CanFrame> feedback;
  std::vector<hal::CanFrame> wire;
  std::array<std::uint8_t, 4> counter{};
  std::array<std::uint8_t, 2> fb_counter{};
  std::int64_t t = 0;
  int runs = 0;
  for (auto _ : state) {
    state.PauseTiming();
    fb.clear_tick();
    feedback.clear();
    wire.clear();
    for (int k = 0; k < kPoses; ++k) {
      for (int arm = 0; arm < 2; ++arm) {
        drivers::JointSample s;
        s.q_urad = {1000 * k, -500000, 0, 300000, 0, 400000, 0};
        s.counter = fb_counter[static_cast<std::size_t>(arm)]++;
        hal::CanFrame f;
        (void)drivers::encode_joint_frame(
            arm == 0 ? drivers::axes::kFeedbackLeftId : drivers::axes::kFeedbackRightId,
            arm == 0 ? drivers::axes::kFeedbackLeftDataId : drivers::axes::kFeedbackRightDataId, s,
            f);
        f.t_rx_ns = t + k * 4'000'000LL;
        (void)fb.on_frame(f);
      }
    }
    for (int i = 0; i < kFrames; ++i) {
      // Two frames per pose.
      wire.push_back(reading_frame(i, counter, t + i * 2'000'000LL + 1'000'000));
    }
    state.ResumeTiming();
    for (const auto& f : wire)
      (void)path->on_frame(f);
    path->run(t + kPoses * 4'000'000LL, fb);
    benchmark::DoNotOptimize(path->obstacles().count);
    runs = path->pose_groups();
    t += kPoses * 4'000'000LL;
  }
  state.counters["readings"] = 2.0 * kFrames;
  state.counters["pose_runs"] = runs;
}
BENCHMARK(BM_SensorPathTickAfterStall);

}  // namespace

BENCHMARK_MAIN();

// SimulatedBoards: the infrared sensor boards of both arms as the firmware meets them on the
// sensor bus. Every spot of the robot model's layout measures on its own schedule (the Sharp
// model of sim-bus/ir_spot_model.hpp), casting its beam against the people and fixtures of the
// cell and both arms' own capsules at the current joint positions; each board sends its new
// readings two per frame, and a status frame every 40 ms (drivers/ir_board/ir_board.hpp).
// Fixed capacities; no allocation after construction. Deterministic for a given seed.
#pragma once

#include <array>
#include <cstdint>

#include "control/robot_model.hpp"
#include "drivers/ir_board/ir_board.hpp"
#include "hal/can_bus.hpp"
#include "sim/ir_spot_model.hpp"
#include "sim/world_geometry.hpp"

namespace tcss::sim {

inline constexpr int kMaxPeople = 8;
inline constexpr int kMaxBodyCapsules = 16;
inline constexpr int kMaxWorldBoxes = 32;

/// A person as a set of capsules (torso, head, arms, legs), in world coordinates now.
struct PersonPose {
  std::array<Capsule, kMaxBodyCapsules> parts{};
  int part_count = 0;
};

/// The cell at one instant: people and fixtures (the arms are given separately).
struct WorldState {
  std::array<PersonPose, kMaxPeople> people{};
  int person_count = 0;
  std::array<Box, kMaxWorldBoxes> boxes{};
  int box_count = 0;
};

/// A simple standing person: legs, torso, head and two arms hanging, feet at `feet`.
PersonPose standing_person(const Vec3& feet, double height_m = 1.75) noexcept;

/// What each spot last measured (for tests and the report).
struct SpotTruth {
  double true_m = kNoHit;
  std::uint16_t reported = drivers::ir_board::kNothingInRange;
  int hit = 0;  ///< 0 nothing, 1 person, 2 fixture, 3 own robot
};

class SimulatedBoards {
 public:
  SimulatedBoards(const control::RobotModel& model, const SpotModelParams& params,
                  std::uint64_t seed) noexcept;

  /// @rt_safe Advances to time t_ns: spots due measure against `world` and the arms at q,
  /// and the boards send what they have. Returns frames sent.
  int step(std::int64_t t_ns, const std::array<control::JointVec, control::kArms>& q,
           const WorldState& world, hal::CanBus& bus) noexcept;

  [[nodiscard]] const SpotTruth& truth(int arm, int spot) const noexcept {
    return truth_[static_cast<std::size_t>(arm)][static_cast<std::size_t>(spot)];
  }
  [[nodiscard]] std::uint64_t frames_sent() const noexcept { return sent_; }
  [[nodiscard]] std::uint64_t send_failures() const noexcept { return failures_; }
  /// While false the spots do not measure (their slots pass unused) and the boards send only
  /// status frames: the simulation does not know the arms' pose yet (no axes feedback).
  void set_measuring(bool on) noexcept { measuring_ = on; }
  /// Silences board b from t_from_ns to t_to_ns (fault injection).
  void silence_board(int board, std::int64_t t_from_ns, std::int64_t t_to_ns) noexcept;

 private:
  struct Pending {
    std::uint8_t spot;
    std::uint16_t distance;
  };
  int flush_board(int board, std::int64_t t_ns, hal::CanBus& bus, bool all) noexcept;

  const control::RobotModel& model_;
  SpotModelParams params_;
  Rng rng_;
  std::array<std::array<std::int64_t, control::kMaxSpotsPerArm>, control::kArms> next_ns_{};
  std::array<std::array<SpotTruth, control::kMaxSpotsPerArm>, control::kArms> truth_{};
  std::array<std::array<Pending, 32>, drivers::ir_board::kMaxBoards> pending_{};
  std::array<int, drivers::ir_board::kMaxBoards> pending_count_{};
  std::array<std::uint8_t, drivers::ir_board::kMaxBoards> spots_on_board_{};
  std::array<std::uint8_t, drivers::ir_board::kMaxBoards> reading_counter_{};
  std::array<std::uint8_t, drivers::ir_board::kMaxBoards> status_counter_{};
  std::array<std::int64_t, drivers::ir_board::kMaxBoards> next_status_ns_{};
  std::array<std::int64_t, drivers::ir_board::kMaxBoards> silent_from_{};
  std::array<std::int64_t, drivers::ir_board::kMaxBoards> silent_to_{};
  bool started_ = false;
  bool measuring_ = true;
  std::uint64_t sent_ = 0;
  std::uint64_t failures_ = 0;
};

}  // namespace tcss::sim

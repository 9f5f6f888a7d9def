#include "sim/simulated_boards.hpp"

#include <algorithm>

#include "control/kinematics.hpp"

namespace tcss::sim {

namespace ir = drivers::ir_board;

PersonPose standing_person(const Vec3& feet, double height_m) noexcept {
  const double s = height_m / 1.75;
  const Vec3 up = Vec3::UnitZ();
  PersonPose p;
  auto add = [&](const Vec3& a, const Vec3& b, double r) {
    p.parts[static_cast<std::size_t>(p.part_count++)] = Capsule{feet + s * a, feet + s * b, s * r};
  };
  add(Vec3(0, 0.1, 0.08), Vec3(0, 0.1, 0.85), 0.07);      // left leg
  add(Vec3(0, -0.1, 0.08), Vec3(0, -0.1, 0.85), 0.07);    // right leg
  add(Vec3(0, 0, 0.95), Vec3(0, 0, 1.40), 0.16);          // torso
  add(Vec3(0, 0, 1.62), Vec3(0, 0, 1.63), 0.11);          // head
  add(Vec3(0, 0.24, 1.40), Vec3(0, 0.26, 0.85), 0.05);    // left arm
  add(Vec3(0, -0.24, 1.40), Vec3(0, -0.26, 0.85), 0.05);  // right arm
  (void)up;
  return p;
}

SimulatedBoards::SimulatedBoards(const control::RobotModel& model, const SpotModelParams& params,
                                 std::uint64_t seed) noexcept
    : model_(model), params_(params), rng_(seed) {
  for (int a = 0; a < control::kArms; ++a) {
    const auto& arm = model_.arms[static_cast<std::size_t>(a)];
    for (int k = 0; k < arm.spot_count; ++k) {
      const auto& s = arm.spots[static_cast<std::size_t>(k)];
      auto& n = spots_on_board_[static_cast<std::size_t>(s.board)];
      n = std::max<std::uint8_t>(n, static_cast<std::uint8_t>(s.index + 1));
    }
  }
  silent_from_.fill(-1);
  silent_to_.fill(-1);
}

void SimulatedBoards::silence_board(int board, std::int64_t t_from_ns,
                                    std::int64_t t_to_ns) noexcept {
  silent_from_[static_cast<std::size_t>(board)] = t_from_ns;
  silent_to_[static_cast<std::size_t>(board)] = t_to_ns;
}

int SimulatedBoards::flush_board(int b, std::int64_t t_ns, hal::CanBus& bus, bool all) noexcept {
  const auto bi = static_cast<std::size_t>(b);
  int sent = 0;
  const bool silent = t_ns >= silent_from_[bi] && t_ns < silent_to_[bi];
  // Readings go out two per frame; an odd one waits for a partner unless `all`.
  while (pending_count_[bi] >= 2 || (all && pending_count_[bi] == 1)) {
    ir::ReadingFrame r;
    r.board = static_cast<std::uint8_t>(b);
    r.counter = reading_counter_[bi];
    r.count = pending_count_[bi] >= 2 ? 2 : 1;
    for (int i = 0; i < r.count; ++i) {
      r.reading[i] = ir::SpotReading{pending_[bi][static_cast<std::size_t>(i)].spot,
                                     pending_[bi][static_cast<std::size_t>(i)].distance};
    }
    for (int i = r.count; i < pending_count_[bi]; ++i) {
      pending_[bi][static_cast<std::size_t>(i - r.count)] =
          pending_[bi][static_cast<std::size_t>(i)];
    }
    pending_count_[bi] -= r.count;
    if (silent) continue;  // the board is dead: its readings never reach the bus
    hal::CanFrame f;
    if (ir::encode_reading(r, f) != drivers::CodecStatus::kOk) {
      ++failures_;
      continue;
    }
    if (bus.try_send(f) == hal::IoResult::kOk) {
      reading_counter_[bi] = static_cast<std::uint8_t>((reading_counter_[bi] + 1) & 15);
      ++sent_;
      ++sent;
    } else {
      ++failures_;
    }
  }
  if (t_ns >= next_status_ns_[bi]) {
    next_status_ns_[bi] += static_cast<std::int64_t>(ir::kStatusPeriodUs) * 1000;
    if (!silent) {
      ir::StatusFrame s{
          static_cast<std::uint8_t>(b), status_counter_[bi], 0, spots_on_board_[bi], 1, 5000, 30};
      hal::CanFrame f;
      if (ir::encode_status(s, f) == drivers::CodecStatus::kOk &&
          bus.try_send(f) == hal::IoResult::kOk) {
        status_counter_[bi] = static_cast<std::uint8_t>((status_counter_[bi] + 1) & 15);
        ++sent_;
        ++sent;
      } else {
        ++failures_;
      }
    }
  }
  return sent;
}

int SimulatedBoards::step(std::int64_t t_ns, const std::array<control::JointVec, control::kArms>& q,
                          const WorldState& world, hal::CanBus& bus) noexcept {
  if (!started_) {
    // Random phase per spot within one period; boards' status frames start together.
    for (int a = 0; a < control::kArms; ++a) {
      for (int k = 0; k < model_.arms[static_cast<std::size_t>(a)].spot_count; ++k) {
        next_ns_[static_cast<std::size_t>(a)][static_cast<std::size_t>(k)] =
            t_ns +
            static_cast<std::int64_t>(rng_.uniform() * static_cast<double>(params_.period_mean_ns));
      }
    }
    next_status_ns_.fill(t_ns);
    started_ = true;
  }
  std::array<control::ArmKinematics, control::kArms> k{};
  std::array<control::JointVec, control::kArms> zero{};
  zero[0].setZero();
  zero[1].setZero();
  (void)control::compute_robot_kinematics(model_, q, zero, k);
  std::array<std::array<Eigen::Isometry3d, control::kLinks>, control::kArms> T{};
  for (int a = 0; a < control::kArms; ++a) {
    (void)control::compute_link_frames(model_.arms[static_cast<std::size_t>(a)],
                                       q[static_cast<std::size_t>(a)],
                                       T[static_cast<std::size_t>(a)]);
  }
  for (int a = 0; a < control::kArms; ++a) {
    const auto& arm = model_.arms[static_cast<std::size_t>(a)];
    for (int s = 0; s < arm.spot_count; ++s) {
      std::int64_t& due = next_ns_[static_cast<std::size_t>(a)][static_cast<std::size_t>(s)];
      if (t_ns < due) continue;
      due += next_period_ns(params_, rng_);
      if (!measuring_) continue;
      const auto& spot = arm.spots[static_cast<std::size_t>(s)];
      const Eigen::Isometry3d W =
          T[static_cast<std::size_t>(a)][static_cast<std::size_t>(spot.link)] * spot.T_link_spot;
      const Vec3 o = W.translation();
      // The beam: the spot's z axis, or the cone of sim/ir_spot_model.hpp (axis and 4 rim rays
      // tilted by the half angle about the spot's x and y axes); the nearest hit counts.
      std::array<Vec3, 5> rays;
      int n_rays = 1;
      rays[0] = W.linear().col(2);
      if (params_.cone) {
        const double c = std::cos(params_.cone_half_angle_rad);
        const double sn = std::sin(params_.cone_half_angle_rad);
        const Vec3 x = W.linear().col(0);
        const Vec3 y = W.linear().col(1);
        rays[1] = c * rays[0] + sn * x;
        rays[2] = c * rays[0] - sn * x;
        rays[3] = c * rays[0] + sn * y;
        rays[4] = c * rays[0] - sn * y;
        n_rays = 5;
      }
      double best = kNoHit;
      int hit = 0;
      for (int ri = 0; ri < n_rays; ++ri) {
        const Vec3& d = rays[static_cast<std::size_t>(ri)];
        for (int p = 0; p < world.person_count; ++p) {
          const PersonPose& person = world.people[static_cast<std::size_t>(p)];
          for (int c = 0; c < person.part_count; ++c) {
            const double t = ray_capsule(o, d, person.parts[static_cast<std::size_t>(c)]);
            if (t < best) {
              best = t;
              hit = 1;
            }
          }
        }
        for (int b = 0; b < world.box_count; ++b) {
          const double t = ray_box(o, d, world.boxes[static_cast<std::size_t>(b)]);
          if (t < best) {
            best = t;
            hit = 2;
          }
        }
        for (int b = 0; b < control::kArms; ++b) {
          for (const auto& l : k[static_cast<std::size_t>(b)].links) {
            const double t = ray_capsule(o, d, Capsule{l.r_start_m, l.r_end_m, l.radius_m});
            // 0: the beam starts inside the capsule. Its own arm's capsules around the spot
            // (the shell it is mounted on, a neighbour's at a joint) do not block it; the
            // other arm's does: that arm covers the spot.
            if (t == 0.0 && b == a) continue;
            if (t < best) {
              best = t;
              hit = 3;
            }
          }
        }
      }
      SpotTruth& tr = truth_[static_cast<std::size_t>(a)][static_cast<std::size_t>(s)];
      tr.true_m = best;
      tr.hit = best == kNoHit ? 0 : hit;
      tr.reported = spot_reading(best, params_, rng_);
      const auto bi = static_cast<std::size_t>(spot.board);
      if (pending_count_[bi] < 32) {
        pending_[bi][static_cast<std::size_t>(pending_count_[bi]++)] =
            Pending{static_cast<std::uint8_t>(spot.index), tr.reported};
      }
    }
  }
  int sent = 0;
  for (int b = 0; b < ir::kMaxBoards; ++b) {
    if (spots_on_board_[static_cast<std::size_t>(b)] == 0) continue;
    // Everything measured this step goes out now: two readings per frame where possible.
    sent += flush_board(b, t_ns, bus, true);
  }
  return sent;
}

}  // namespace tcss::sim

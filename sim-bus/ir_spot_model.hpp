// The simulated Sharp GP2Y0A21YK spot (docs/sensor-model.md): what one spot reports for a true
// distance, and when it reports. Deterministic: all randomness comes from a seeded generator,
// so a scenario gives the same readings on every run.
//
//   range        80..800 mm; beyond 800 mm (or no surface hit) → kNothingInRange
//   below 80 mm  kTooClose (the Sharp's output folds back there and cannot be trusted)
//   noise        Gaussian, σ = 2 mm + 1 % of the distance, then clamped to the range
//   quantisation 1 mm (the wire's resolution)
//   timing       one measurement per period drawn uniformly from 38 ± 10 ms, independently per
//                spot; the first measurement of each spot at a random phase within one period
//   beam         a ray along the spot's z axis, or a cone of 5 rays (axis + 4 at the cone's
//                edge) with half angle atan(60 mm / 800 mm) = 4.3°, matching the 12 cm spot at
//                80 cm; the nearest hit counts
#pragma once

#include <cmath>
#include <cstdint>

#include "drivers/ir_board/ir_board.hpp"

namespace tcss::sim {

/// splitmix64: small, fast, statistically sound for simulation noise; one per scenario.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) noexcept : s_(seed) {}
  std::uint64_t next() noexcept {
    std::uint64_t z = (s_ += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  /// Uniform in [0, 1).
  double uniform() noexcept { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  /// Standard normal (Box–Muller).
  double normal() noexcept {
    const double u1 = 1.0 - uniform();
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }

 private:
  std::uint64_t s_;
};

struct SpotModelParams {
  double sigma_base_mm = 2.0;
  double sigma_rel = 0.01;
  std::int64_t period_mean_ns = 38'000'000;
  std::int64_t period_jitter_ns = 10'000'000;
  bool cone = false;
  double cone_half_angle_rad = 0.07485;  // atan(60 / 800)
};

/// @rt_safe The reading for a true distance (metres, or infinity for no hit).
[[nodiscard]] inline std::uint16_t spot_reading(double true_m, const SpotModelParams& p,
                                                Rng& rng) noexcept {
  namespace ir = drivers::ir_board;
  if (!std::isfinite(true_m) || true_m * 1000.0 > ir::kRangeMaxMm) return ir::kNothingInRange;
  const double true_mm = true_m * 1000.0;
  if (true_mm < ir::kRangeMinMm) return ir::kTooClose;
  double mm = true_mm + (p.sigma_base_mm + p.sigma_rel * true_mm) * rng.normal();
  mm = std::fmin(std::fmax(mm, ir::kRangeMinMm), ir::kRangeMaxMm);
  return static_cast<std::uint16_t>(std::lround(mm));
}

/// @rt_safe The time from one measurement to the next.
[[nodiscard]] inline std::int64_t next_period_ns(const SpotModelParams& p, Rng& rng) noexcept {
  return p.period_mean_ns - p.period_jitter_ns +
         static_cast<std::int64_t>(rng.uniform() * 2.0 * static_cast<double>(p.period_jitter_ns));
}

}  // namespace tcss::sim

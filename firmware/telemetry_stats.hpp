// TelemetryStats: what the telemetry task keeps from the CycleRecords it drains — counts,
// maxima and fixed-bin histograms (no allocation). Read for the summary at exit.
#pragma once

#include <array>
#include <cstdint>

#include "firmware/telemetry.hpp"

namespace tcss::firmware {

/// Histogram of durations with 10 µs bins up to 100 ms (the last bin collects the rest).
class DurationHistogram {
 public:
  static constexpr int kBins = 10'000;
  static constexpr std::int64_t kBinNs = 10'000;

  void add(std::int64_t ns) noexcept {
    std::int64_t b = ns < 0 ? 0 : ns / kBinNs;
    if (b >= kBins) b = kBins - 1;
    ++bins_[static_cast<std::size_t>(b)];
    ++count_;
  }
  /// The upper edge (ns) of the bin holding quantile p in [0, 1]; 0 when empty.
  [[nodiscard]] std::int64_t quantile_ns(double p) const noexcept;
  [[nodiscard]] std::uint64_t count() const noexcept { return count_; }

 private:
  std::array<std::uint32_t, kBins> bins_{};
  std::uint64_t count_ = 0;
};

struct TelemetryStats {
  std::uint64_t records = 0;
  std::uint64_t deadline_misses = 0;
  std::uint64_t catch_up_ticks = 0;
  std::uint64_t skipped_ticks = 0;
  std::uint64_t setpoints_forwarded = 0;
  std::uint64_t hold_frames = 0;
  std::uint64_t hold_cycles = 0;  ///< ticks in which any arm held
  std::int64_t max_latency_ns = 0;
  std::int64_t max_exec_ns = 0;
  std::uint32_t faults = 0;
  std::array<std::uint64_t, kFaultCount> fault_first_tick{};
  // Sensing phase (CycleRecord::sensing).
  std::uint64_t sensor_readings = 0;
  std::uint64_t obstacle_points = 0;  ///< summed over ticks
  std::uint64_t obstacle_ticks = 0;   ///< ticks whose ObstacleSet was not empty
  std::uint32_t max_obstacle_points = 0;
  std::uint64_t camera_points = 0;
  std::uint64_t no_pose_readings = 0;
  std::array<std::uint64_t, 2> max_danger_ticks{};  ///< per arm: force_max_danger ticks
  // Control stage (CycleRecord::control), per arm.
  std::array<double, 2> max_cdf{};                ///< over ticks with a measured danger
  std::array<std::uint64_t, 2> relaxed_ticks{};   ///< some constraint relaxed (cs = 0)
  std::array<std::uint64_t, 2> modified_ticks{};  ///< the law made the set point
  std::uint64_t qp_relaxed_ticks = 0;             ///< the QP needed a relaxation
  std::uint64_t qp_fallback_ticks = 0;            ///< ... and fell back to braking
  DurationHistogram latency;
  DurationHistogram exec;
  CycleRecord last{};

  /// Telemetry task only.
  void add(const CycleRecord& r) noexcept;
};

}  // namespace tcss::firmware

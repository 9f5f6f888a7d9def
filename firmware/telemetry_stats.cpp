#include "firmware/telemetry_stats.hpp"

namespace tcss::firmware {

std::int64_t DurationHistogram::quantile_ns(double p) const noexcept {
  if (count_ == 0) return 0;
  const auto target = static_cast<std::uint64_t>(p * static_cast<double>(count_ - 1)) + 1;
  std::uint64_t seen = 0;
  for (int b = 0; b < kBins; ++b) {
    seen += bins_[static_cast<std::size_t>(b)];
    if (seen >= target) return (b + 1) * kBinNs;
  }
  return kBins * kBinNs;
}

void TelemetryStats::add(const CycleRecord& r) noexcept {
  ++records;
  if (r.deadline_miss) ++deadline_misses;
  if (r.catch_up) ++catch_up_ticks;
  skipped_ticks += r.skipped_before;
  setpoints_forwarded += r.setpoints_forwarded;
  hold_frames += r.hold_frames;
  if (r.reaction[0] == Reaction::kHold || r.reaction[1] == Reaction::kHold) ++hold_cycles;
  if (r.latency_ns > max_latency_ns) max_latency_ns = r.latency_ns;
  if (r.exec_ns > max_exec_ns) max_exec_ns = r.exec_ns;
  const std::uint32_t raised = r.faults & ~faults;
  for (int b = 0; b < kFaultCount; ++b) {
    if ((raised >> b) & 1u) fault_first_tick[static_cast<std::size_t>(b)] = r.tick;
  }
  faults |= r.faults;
  sensor_readings += r.sensing.readings;
  obstacle_points += r.sensing.obstacle_points;
  if (r.sensing.obstacle_points > 0) ++obstacle_ticks;
  if (r.sensing.obstacle_points > max_obstacle_points) {
    max_obstacle_points = r.sensing.obstacle_points;
  }
  camera_points += r.sensing.camera_points;
  no_pose_readings += r.sensing.no_pose;
  for (int a = 0; a < 2; ++a) {
    if (r.sensing.force_max_danger[static_cast<std::size_t>(a)]) {
      ++max_danger_ticks[static_cast<std::size_t>(a)];
    }
  }
  for (int a = 0; a < 2; ++a) {
    const ControlArmRecord& c = r.control.arm[static_cast<std::size_t>(a)];
    const auto i = static_cast<std::size_t>(a);
    if (c.cdf < 1e9 && c.cdf > max_cdf[i]) max_cdf[i] = c.cdf;
    bool relaxed = false;
    for (const std::uint8_t v : c.cs)
      relaxed = relaxed || v == 0;
    relaxed_ticks[i] += relaxed ? 1 : 0;
    modified_ticks[i] += c.modified ? 1 : 0;
  }
  qp_relaxed_ticks += r.control.qp_relaxation != 0 ? 1 : 0;
  qp_fallback_ticks += r.control.qp_fallback ? 1 : 0;
  latency.add(r.latency_ns);
  exec.add(r.exec_ns);
  last = r;
}

}  // namespace tcss::firmware

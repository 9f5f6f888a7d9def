// The join of a real-time run's two views (docs/scenarios.md): the world samples its ticks in
// tcss-scenario, the firmware traces its own in tcss-firmware (docs/logs.md), both on
// CLOCK_MONOTONIC of the same machine. Each world sample takes the firmware tick due last at or
// before it, so the control data in a trace.csv row is the firmware's latest decision at the
// moment the world read the set points.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace tcss::scenario {

/// For each of `sample_ns`, the index into `due_ns` (ascending due times of the firmware's
/// ticks) of the tick due last at or before the sample, or -1 when there is none or it is
/// older than `max_age_ns` (its row was lost, or the firmware had not started). The samples
/// need not be sorted.
[[nodiscard]] std::vector<std::ptrdiff_t> join_ticks(const std::vector<std::int64_t>& sample_ns,
                                                     const std::vector<std::int64_t>& due_ns,
                                                     std::int64_t max_age_ns);

}  // namespace tcss::scenario

// The "sensing" block of summary.json (docs/logs.md): per-board counters and obstacle totals.
// Exit-time code.
#pragma once

#include <nlohmann/json.hpp>

#include "firmware/telemetry_stats.hpp"

namespace tcss::firmware {

[[nodiscard]] nlohmann::json sensing_summary_json(const TelemetryStats& stats);

}  // namespace tcss::firmware

// The firmware's per-tick trace (tcss-firmware --trace FILE, docs/logs.md): one CSV row per
// CycleRecord the telemetry task drains, with the tick's CLOCK_MONOTONIC due time and its
// control and sensing fields. Written and read off the cycle path (telemetry thread, tools).
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

#include "firmware/telemetry.hpp"

namespace tcss::firmware {

/// Writes the header line. Returns false when the stream reports an error.
bool write_trace_header(std::FILE* f) noexcept;

/// Writes the row of `r` (no allocation: fprintf into the stream's buffer). Returns false when
/// the stream reports an error.
bool write_trace_row(std::FILE* f, const CycleRecord& r) noexcept;

/// Parses one row written by write_trace_row into the fields it carries (others stay at their
/// defaults). Returns false, with `why` set, when the line is not such a row.
bool parse_trace_row(std::string_view line, CycleRecord& r, std::string& why);

/// Reads a whole trace file. Throws std::runtime_error ("file:line: sentence") on a missing
/// file, a foreign header or a malformed row.
std::vector<CycleRecord> read_trace(const std::string& path);

}  // namespace tcss::firmware

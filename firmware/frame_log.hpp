// The firmware's frame log: every frame received on or sent to the three buses, in candump
// format (docs/logs.md), written off the cycle path.
#pragma once

#include <array>
#include <memory>
#include <string>

#include "firmware/frame_tap.hpp"
#include "firmware/telemetry.hpp"

namespace tcss::firmware {

class FrameLog : public FrameTap {
 public:
  /// Frames that could not be logged (ring full), and frames written so far.
  [[nodiscard]] virtual std::uint64_t lost() const noexcept = 0;
  [[nodiscard]] virtual std::uint64_t written() const noexcept = 0;
  /// Drains everything and closes the file. Not real-time.
  virtual void close() = 0;
};

/// Opens `path` for writing, with `iface` naming each bus in the log lines. nullptr + error
/// on failure.
std::unique_ptr<FrameLog> open_frame_log(const std::string& path,
                                         const std::array<std::string, kBuses>& iface,
                                         std::string& error);

}  // namespace tcss::firmware

// Depth-camera skeleton points (thesis, section 6.4.2): a second, optional obstacle source.
// A camera driver outside the real-time tasks tracks people's skeletons and hands each frame's
// joint positions, already in the cell's world frame, to the sensing phase through a ring;
// the sensing phase adds the newest frame's points to the tick's ObstacleSet (docs/sensor-model.md,
// "Depth camera").
#pragma once

#include <array>
#include <cstdint>

#include "hal/spsc_ring.hpp"

namespace tcss::firmware {

inline constexpr int kMaxSkeletonPoints = 32;

/// One camera frame: skeleton joints of every tracked person (STYLE.md 6: sample and publish
/// time, source, sequence, health).
struct SkeletonFrame {
  std::uint64_t seq = 0;
  std::int64_t t_sample_ns = 0;   ///< exposure time on the firmware's monotonic clock
  std::int64_t t_publish_ns = 0;  ///< when the driver pushed it
  std::uint8_t camera = 0;
  std::uint8_t health = 0;  ///< 0: tracking; anything else: the frame is ignored
  /// [x, y, z] in metres, world frame (plain doubles: the ring needs trivially copyable data).
  std::array<std::array<double, 3>, kMaxSkeletonPoints> points_world_m{};
  int count = 0;
};

/// Ring from the camera driver (producer, non-real-time) to the sensing phase of the control
/// task (consumer). Depth 8 frames (the camera's 30 Hz against the 4 ms tick: never more than
/// one frame per tick in normal running).
using SkeletonRing = hal::SpscRing<SkeletonFrame, 8>;

/// Frames older than this at a tick are not used (three 30 Hz camera periods).
inline constexpr std::int64_t kDefaultCameraMaxAgeNs = 100'000'000;

}  // namespace tcss::firmware

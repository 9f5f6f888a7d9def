#include "firmware/sensing_summary.hpp"

#include "drivers/joint_stream/stream_monitor.hpp"

namespace tcss::firmware {

nlohmann::json sensing_summary_json(const TelemetryStats& s) {
  using nlohmann::json;
  const SensingRecord& last = s.last.sensing;
  json boards = json::array();
  int heard = 0;
  for (int b = 0; b < kTelemetryBoards; ++b) {
    const BoardRecord& r = last.boards[static_cast<std::size_t>(b)];
    if (!r.configured) continue;
    if (r.readings > 0) ++heard;
    boards.push_back({{"board", b},
                      {"state", drivers::to_string(static_cast<drivers::LinkState>(r.state))},
                      {"readings", r.readings},
                      {"errors", r.errors},
                      {"frames_lost", r.frames_lost}});
  }
  return {{"enabled", last.enabled},
          {"boards_configured", boards.size()},
          {"boards_heard", heard},
          {"readings", s.sensor_readings},
          {"obstacle_points", s.obstacle_points},
          {"obstacle_ticks", s.obstacle_ticks},
          {"max_obstacle_points", s.max_obstacle_points},
          {"camera_points", s.camera_points},
          {"no_pose_readings", s.no_pose_readings},
          {"max_danger_ticks", {s.max_danger_ticks[0], s.max_danger_ticks[1]}},
          {"boards", boards}};
}

}  // namespace tcss::firmware

// A bench log recorded in lockstep: the lockstep rig (firmware cycle, emulated main computer,
// emulated axes computer, in-memory buses, fake clock) runs for a number of ticks while a
// listener on each bus hands every frame to the candump writer (hal::LogWriter, virtual time
// written as given). The result is what tcss's frame log holds after `make run`: controller
// set points on vcan1, the firmware's set points and the axes feedback on vcan2.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "hal/log_writer.hpp"
#include "lockstep_rig.hpp"

namespace tcss::test {

struct RecordingPlan {
  std::uint64_t ticks = 250;
  /// The main computer is silent for gap_ticks ticks from tick gap_from (-1: never): the
  /// firmware holds, then latches controller_lost.
  std::int64_t gap_from = -1;
  std::uint64_t gap_ticks = 0;
};

/// Records `plan` into `path`. False with `error` set when the file cannot be written.
inline bool record_lockstep_log(const std::string& path, const RecordingPlan& plan,
                                std::string& error, std::uint64_t* frames = nullptr) {
  auto rig = std::make_unique<LockstepRig>();
  std::array<hal::MemoryCanBus*, 3> listen{rig->sensor_hub.attach(), rig->controller_hub.attach(),
                                           rig->axes_hub.attach()};
  hal::LogWriter log;
  hal::LogWriterOptions o;
  o.path = path;
  o.interfaces = {"vcan0", "vcan1", "vcan2"};
  o.producers = 1;
  o.ring_capacity = 1024;
  o.time_base = hal::LogTimeBase::kAsGiven;
  o.start_thread = false;
  o.report_on_close = false;
  if (!log.open(o)) {
    error = log.error();
    return false;
  }
  for (std::uint64_t k = 0; k < plan.ticks; ++k) {
    const auto ik = static_cast<std::int64_t>(k);
    rig->controller_silent = plan.gap_from >= 0 && ik >= plan.gap_from &&
                             ik < plan.gap_from + static_cast<std::int64_t>(plan.gap_ticks);
    rig->step();
    for (std::uint16_t b = 0; b < 3; ++b) {
      hal::CanFrame f;
      while (listen[b]->try_receive(f) == hal::IoResult::kOk)
        (void)log.write_from_rt(b, f, f.t_rx_ns);
    }
    log.pump();
  }
  if (frames != nullptr) *frames = log.frames_offered();
  if (!log.close() || log.frames_lost() != 0) {
    error = path + ": the recording lost frames or could not be written";
    return false;
  }
  return true;
}

}  // namespace tcss::test

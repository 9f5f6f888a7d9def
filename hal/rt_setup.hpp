// Real-time set-up of the calling process/thread: mlockall, SCHED_FIFO priority, CPU
// affinity, stack prefault. Each step degrades with one clear warning when not permitted
// (e.g. not root, no CAP_SYS_NICE, RLIMIT_MEMLOCK too small); init-time only.
#pragma once

#include <cstddef>
#include <string>

namespace tcss::hal {

struct RtOptions {
  bool lock_memory = true;  ///< mlockall(MCL_CURRENT | MCL_FUTURE)
  int fifo_priority = 80;   ///< SCHED_FIFO priority; 0 keeps SCHED_OTHER
  int cpu = -1;             ///< pin to this CPU; -1 leaves affinity alone
  std::size_t prefault_stack_bytes = std::size_t{256} * 1024;
};

struct RtReport {
  bool memory_locked = false;
  bool fifo = false;
  bool pinned = false;
  std::string warnings;  ///< one sentence per step that could not be applied
};

/// Applies mlockall (process-wide) and stack prefault. Call once early in main().
RtReport setup_process_rt(const RtOptions& opt);

/// Applies SCHED_FIFO and affinity to the calling thread.
RtReport setup_thread_rt(const RtOptions& opt);

}  // namespace tcss::hal

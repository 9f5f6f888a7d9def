#include "hal/rt_setup.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>

#include <cerrno>
#include <cstring>

namespace tcss::hal {
namespace {

// Touch a stack region once so later page faults on it do not happen on the cycle path.
__attribute__((noinline)) void prefault_stack(std::size_t bytes) {
  constexpr std::size_t kChunk = 4096;
  unsigned char buf[kChunk];
  std::memset(buf, 0, sizeof buf);
  asm volatile("" : : "r"(buf) : "memory");
  if (bytes > kChunk) prefault_stack(bytes - kChunk);
}

}  // namespace

RtReport setup_process_rt(const RtOptions& opt) {
  RtReport r;
  if (opt.lock_memory) {
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
      r.memory_locked = true;
    } else {
      r.warnings += std::string("mlockall failed (") + std::strerror(errno) +
                    "): memory may page out; run as root or raise RLIMIT_MEMLOCK. ";
    }
  }
  if (opt.prefault_stack_bytes > 0) prefault_stack(opt.prefault_stack_bytes);
  return r;
}

RtReport setup_thread_rt(const RtOptions& opt) {
  RtReport r;
  if (opt.fifo_priority > 0) {
    sched_param sp{};
    sp.sched_priority = opt.fifo_priority;
    const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
    if (rc == 0) {
      r.fifo = true;
    } else {
      r.warnings += std::string("SCHED_FIFO priority ") + std::to_string(opt.fifo_priority) +
                    " refused (" + std::strerror(rc) +
                    "): running with normal scheduling; run as root or grant CAP_SYS_NICE. ";
    }
  }
  if (opt.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(opt.cpu, &set);
    const int rc = pthread_setaffinity_np(pthread_self(), sizeof set, &set);
    if (rc == 0) {
      r.pinned = true;
    } else {
      r.warnings += std::string("pinning to CPU ") + std::to_string(opt.cpu) + " failed (" +
                    std::strerror(rc) + "). ";
    }
  }
  return r;
}

}  // namespace tcss::hal

#include "hal/sim_can_bus.hpp"

#include <fcntl.h>
#include <linux/futex.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <ctime>

#include "hal/clock.hpp"

namespace tcss::hal {
namespace sim_detail {

inline constexpr std::uint64_t kMagic = 0x7463'7373'6275'7302ULL;  // "tcssbus" layout 2
inline constexpr std::size_t kWords = sizeof(CanFrame) / sizeof(std::uint64_t);
static_assert(sizeof(CanFrame) % sizeof(std::uint64_t) == 0);

// One slot. seq is 2·(index+1) once the frame with global index `index` is complete and
// odd while a sender writes it. The frame is stored as relaxed atomic words so a reader racing
// a writer is well defined; the seq check afterwards discards a torn copy.
struct alignas(64) Slot {
  std::atomic<std::uint64_t> seq;
  std::atomic<std::uint32_t> sender;
  std::atomic<std::uint64_t> words[kWords];
};

struct Segment {
  std::atomic<std::uint64_t> magic;
  std::atomic<std::uint32_t> next_node;
  std::atomic<std::uint32_t> futex_word;  // bumped by every send; readers wait on it
  std::atomic<std::uint32_t> waiters;
  alignas(64) std::atomic<std::uint64_t> write_index;
  alignas(64) Slot slots[SimCanBus::kSlots];
};
static_assert(std::atomic<std::uint64_t>::is_always_lock_free);
static_assert(std::atomic<std::uint32_t>::is_always_lock_free);

}  // namespace sim_detail

using sim_detail::Segment;
using sim_detail::Slot;

namespace {

std::string shm_name(const std::string& bus) {
  return "/tcss-bus-" + bus;
}

bool valid_bus_name(const std::string& name) {
  if (name.empty() || name.size() > 32) return false;
  for (char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '-' || c == '.';
    if (!ok) return false;
  }
  return true;
}

long futex(std::atomic<std::uint32_t>* addr, int op, std::uint32_t val, const timespec* ts) {
  // Shared (not FUTEX_PRIVATE) futex: the word lives in memory mapped by several processes.
  return syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(addr), op, val, ts, nullptr, 0);
}

}  // namespace

SimCanBus::~SimCanBus() {
  close();
}

bool SimCanBus::unlink(const std::string& name) {
  return shm_unlink(shm_name(name).c_str()) == 0;
}

bool SimCanBus::open(const std::string& name, const CanBusOptions& opt) {
  close();
  if (!valid_bus_name(name)) {
    error_ = "sim bus name '" + name + "' is invalid: use 1-32 characters of [A-Za-z0-9_.-]";
    return false;
  }
  const std::string path = shm_name(name);
  bool creator = true;
  int fd = ::shm_open(path.c_str(), O_RDWR | O_CREAT | O_EXCL, 0660);
  if (fd < 0 && errno == EEXIST) {
    creator = false;
    fd = ::shm_open(path.c_str(), O_RDWR, 0660);
  }
  if (fd < 0) {
    last_errno_ = errno;
    error_ = "cannot open sim bus '" + name + "' (/dev/shm" + path + "): " + std::strerror(errno);
    return false;
  }
  if (creator && ::ftruncate(fd, sizeof(Segment)) != 0) {
    last_errno_ = errno;
    error_ = "cannot size sim bus '" + name + "': " + std::strerror(errno);
    ::close(fd);
    return false;
  }
  if (!creator) {
    // The creator may still be sizing the segment: wait (bounded) for the full size.
    struct stat st {};
    for (int i = 0; i < 2000; ++i) {
      if (::fstat(fd, &st) == 0 && static_cast<std::size_t>(st.st_size) >= sizeof(Segment)) break;
      ::usleep(1000);
    }
    if (static_cast<std::size_t>(st.st_size) < sizeof(Segment)) {
      error_ = "sim bus '" + name + "' exists with the wrong size; remove /dev/shm" + path;
      ::close(fd);
      return false;
    }
  }
  void* mem = ::mmap(nullptr, sizeof(Segment), PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
  ::close(fd);
  if (mem == MAP_FAILED) {
    last_errno_ = errno;
    error_ = "cannot map sim bus '" + name + "': " + std::strerror(errno);
    return false;
  }
  auto* seg = static_cast<Segment*>(mem);
  if (creator) {
    // A fresh segment is zero-filled: every slot's seq 0 means "never written".
    seg->write_index.store(0, std::memory_order_relaxed);
    seg->next_node.store(1, std::memory_order_relaxed);
    seg->magic.store(sim_detail::kMagic, std::memory_order_release);
  } else {
    bool ready = false;
    for (int i = 0; i < 2000 && !ready; ++i) {
      ready = seg->magic.load(std::memory_order_acquire) == sim_detail::kMagic;
      if (!ready) ::usleep(1000);
    }
    if (!ready) {
      error_ = "sim bus '" + name + "' has an unknown layout (older tcss?); remove /dev/shm" + path;
      ::munmap(mem, sizeof(Segment));
      return false;
    }
  }
  seg_ = seg;
  node_id_ = seg_->next_node.fetch_add(1, std::memory_order_relaxed);
  cursor_ = seg_->write_index.load(std::memory_order_acquire);  // join: only new frames
  opt_ = opt;
  name_ = name;
  stats_ = CanBusStats{};
  error_.clear();
  return true;
}

void SimCanBus::close() noexcept {
  if (seg_ != nullptr) {
    ::munmap(seg_, sizeof(Segment));
    seg_ = nullptr;
  }
}

IoResult SimCanBus::try_send(const CanFrame& frame) noexcept {
  if (seg_ == nullptr) {
    ++stats_.tx_errors;
    last_errno_ = EBADF;
    return IoResult::kError;
  }
  const bool bad_len =
      frame.is_fd() ? (!valid_fd_len(frame.len) || !opt_.fd) : frame.len > kCanMaxDlen;
  if (bad_len) {
    ++stats_.tx_errors;
    last_errno_ = EINVAL;
    return IoResult::kError;
  }
  CanFrame f = frame;
  f.flags = static_cast<std::uint8_t>(f.flags & ~kFlagEcho);
  f.t_rx_ns = monotonic_now_ns();
  const std::uint64_t index = seg_->write_index.fetch_add(1, std::memory_order_acq_rel);
  Slot& slot = seg_->slots[index & (kSlots - 1)];
  // Seqlock without fences (ThreadSanitizer understands it): the release stores of the words
  // keep the odd sequence number ahead of them; free on x86.
  slot.seq.store(2 * index + 1, std::memory_order_relaxed);
  std::uint64_t words[sim_detail::kWords];
  std::memcpy(words, &f, sizeof f);
  for (std::size_t i = 0; i < sim_detail::kWords; ++i) {
    slot.words[i].store(words[i], std::memory_order_release);
  }
  slot.sender.store(node_id_, std::memory_order_relaxed);
  slot.seq.store(2 * index + 2, std::memory_order_release);
  seg_->futex_word.fetch_add(1, std::memory_order_release);
  if (seg_->waiters.load(std::memory_order_acquire) != 0) {
    futex(&seg_->futex_word, FUTEX_WAKE, 0x7fffffff, nullptr);
  }
  ++stats_.tx_frames;
  return IoResult::kOk;
}

IoResult SimCanBus::try_receive(CanFrame& frame) noexcept {
  if (seg_ == nullptr) {
    ++stats_.rx_errors;
    last_errno_ = EBADF;
    return IoResult::kError;
  }
  if (!opt_.rx_enabled) return IoResult::kEmpty;
  // Bounded: at most kSlots slots are examined per call (own and filtered frames are skipped).
  for (std::size_t guard = 0; guard < kSlots; ++guard) {
    const std::uint64_t write = seg_->write_index.load(std::memory_order_acquire);
    if (cursor_ >= write) return IoResult::kEmpty;
    if (write - cursor_ > kSlots) {
      // Lapped: the oldest frames were overwritten before this node read them.
      const std::uint64_t resume = write - kSlots / 2;
      stats_.rx_overflows += resume - cursor_;
      cursor_ = resume;
    }
    Slot& slot = seg_->slots[cursor_ & (kSlots - 1)];
    const std::uint64_t want = 2 * cursor_ + 2;
    const std::uint64_t s1 = slot.seq.load(std::memory_order_acquire);
    if (s1 < want) {
      // Claimed but not yet published by its sender: try again later, never wait here. A
      // sender that died between claim and publish would block the node forever; once a
      // quarter of the ring has been published behind such a slot it is skipped as lost.
      if (write - cursor_ <= kSlots / 4) return IoResult::kEmpty;
      ++stats_.rx_overflows;
      ++cursor_;
      continue;
    }
    if (s1 > want) {
      ++stats_.rx_overflows;
      ++cursor_;
      continue;
    }
    std::uint64_t words[sim_detail::kWords];
    // Acquire loads keep the second sequence read after the copy.
    for (std::size_t i = 0; i < sim_detail::kWords; ++i) {
      words[i] = slot.words[i].load(std::memory_order_acquire);
    }
    const std::uint32_t sender = slot.sender.load(std::memory_order_acquire);
    const std::uint64_t s2 = slot.seq.load(std::memory_order_relaxed);
    ++cursor_;
    if (s2 != want) {
      ++stats_.rx_overflows;  // overwritten while copying
      continue;
    }
    CanFrame f;
    std::memcpy(&f, words, sizeof f);
    if (sender == node_id_) {
      if (!opt_.receive_own) continue;
      f.flags = static_cast<std::uint8_t>(f.flags | kFlagEcho);
    }
    if ((f.is_fd() && !opt_.fd) || !passes_filters(opt_, f)) {
      ++stats_.filtered_out;
      continue;
    }
    if (f.is_error()) ++stats_.error_frames;
    frame = f;
    ++stats_.rx_frames;
    return IoResult::kOk;
  }
  return IoResult::kEmpty;
}

bool SimCanBus::wait_for_frame(std::int64_t timeout_ns) noexcept {
  if (seg_ == nullptr) return false;
  const std::uint32_t seen = seg_->futex_word.load(std::memory_order_acquire);
  if (cursor_ < seg_->write_index.load(std::memory_order_acquire)) return true;
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(timeout_ns / kNsPerS);
  ts.tv_nsec = static_cast<long>(timeout_ns % kNsPerS);
  seg_->waiters.fetch_add(1, std::memory_order_acq_rel);
  // Sleeps only while futex_word still equals `seen`: a send in between returns at once.
  futex(&seg_->futex_word, FUTEX_WAIT, seen, &ts);
  seg_->waiters.fetch_sub(1, std::memory_order_acq_rel);
  return cursor_ < seg_->write_index.load(std::memory_order_acquire);
}

}  // namespace tcss::hal

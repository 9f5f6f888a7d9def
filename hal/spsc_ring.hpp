// SpscRing<T, N>: a fixed-capacity, lock-free, single-producer single-consumer ring.
//
// Exactly one thread calls the producer side (try_push) and exactly one thread calls the
// consumer side (try_pop, front, pop); which threads these are is stated where each ring is
// declared. N is a compile-time power of two; storage lives inside the object, so a ring
// never allocates. A full ring refuses the push and counts a drop: a push never blocks and
// never overwrites. The two indices sit on separate cache lines so the two sides do not
// false-share (STYLE.md 5).
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <type_traits>

namespace tcss::hal {

inline constexpr std::size_t kCacheLine = 64;

template <typename T, std::size_t N>
class SpscRing {
  static_assert(N >= 2 && (N & (N - 1)) == 0, "SpscRing capacity must be a power of two");
  static_assert(std::is_trivially_copyable_v<T>, "SpscRing holds trivially copyable messages");

 public:
  static constexpr std::size_t kCapacity = N;

  /// @rt_safe Producer side. False (and a counted drop) when the ring is full.
  [[nodiscard]] bool try_push(const T& value) noexcept {
    const std::size_t head = head_.load(std::memory_order_relaxed);
    if (head - tail_cache_ == N) {
      tail_cache_ = tail_.load(std::memory_order_acquire);
      if (head - tail_cache_ == N) {
        drops_.fetch_add(1, std::memory_order_relaxed);
        return false;
      }
    }
    slots_[head & (N - 1)] = value;
    head_.store(head + 1, std::memory_order_release);
    return true;
  }

  /// @rt_safe Consumer side. False when the ring is empty.
  [[nodiscard]] bool try_pop(T& out) noexcept {
    const T* f = front();
    if (f == nullptr) return false;
    out = *f;
    pop();
    return true;
  }

  /// @rt_safe Consumer side: the oldest element without removing it, or nullptr when empty.
  [[nodiscard]] const T* front() noexcept {
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_cache_) {
      head_cache_ = head_.load(std::memory_order_acquire);
      if (tail == head_cache_) return nullptr;
    }
    return &slots_[tail & (N - 1)];
  }

  /// @rt_safe Consumer side: removes the element front() returned. Only after a non-null front().
  void pop() noexcept {
    tail_.store(tail_.load(std::memory_order_relaxed) + 1, std::memory_order_release);
  }

  /// Elements currently held (approximate while the other side runs).
  [[nodiscard]] std::size_t size() const noexcept {
    return head_.load(std::memory_order_acquire) - tail_.load(std::memory_order_acquire);
  }
  [[nodiscard]] bool empty() const noexcept { return size() == 0; }
  /// Pushes refused because the ring was full, since construction. Any thread may read it.
  [[nodiscard]] std::uint64_t drops() const noexcept {
    return drops_.load(std::memory_order_relaxed);
  }

 private:
  // Producer-owned line: write index and the producer's cached view of the read index.
  alignas(kCacheLine) std::atomic<std::size_t> head_{0};
  std::size_t tail_cache_ = 0;
  std::atomic<std::uint64_t> drops_{0};
  // Consumer-owned line: read index and the consumer's cached view of the write index.
  alignas(kCacheLine) std::atomic<std::size_t> tail_{0};
  std::size_t head_cache_ = 0;
  alignas(kCacheLine) std::array<T, N> slots_{};
};

}  // namespace tcss::hal

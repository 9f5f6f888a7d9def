// Heap-operation counter for "no allocation" tests. Include in exactly ONE translation unit of
// a test binary: it replaces the global operator new/delete (all forms) and, on glibc builds
// without sanitizers, malloc/calloc/realloc/free, counting every call into atomic counters.
//
//   const tcss::test::AllocCounter counter;
//   run_the_cycle();
//   EXPECT_EQ(counter.allocations(), 0);
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <new>

// malloc family hooks (C code, Eigen's aligned_malloc): glibc lets an executable interpose these
// and still reach the real allocator through __libc_*. Not with sanitizers (they own malloc).
#if defined(__GLIBC__) && !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
#define TCSS_ALLOC_COUNTER_HAS_MALLOC_HOOKS 1
#else
#define TCSS_ALLOC_COUNTER_HAS_MALLOC_HOOKS 0
#endif

namespace tcss::test {

inline std::atomic<long> g_alloc_count{0};  ///< new, new[], malloc, calloc, realloc
inline std::atomic<long> g_free_count{0};   ///< delete, delete[], free (non-null)

/// Counts heap operations since its construction.
class AllocCounter {
 public:
  AllocCounter() noexcept
      : alloc_start_(g_alloc_count.load(std::memory_order_relaxed)),
        free_start_(g_free_count.load(std::memory_order_relaxed)) {}
  [[nodiscard]] long allocations() const noexcept {
    return g_alloc_count.load(std::memory_order_relaxed) - alloc_start_;
  }
  [[nodiscard]] long frees() const noexcept {
    return g_free_count.load(std::memory_order_relaxed) - free_start_;
  }

 private:
  long alloc_start_;
  long free_start_;
};

namespace detail {
// With the malloc hooks, operator new is counted once, by the malloc it calls.
inline void count_alloc() noexcept {
  if (TCSS_ALLOC_COUNTER_HAS_MALLOC_HOOKS == 0)
    g_alloc_count.fetch_add(1, std::memory_order_relaxed);
}
inline void* counted_alloc(std::size_t n) {
  count_alloc();
  void* p = std::malloc(n == 0 ? 1 : n);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
inline void* counted_aligned_alloc(std::size_t n, std::align_val_t al) {
  count_alloc();
  const auto a = static_cast<std::size_t>(al);
  const std::size_t size = ((n == 0 ? 1 : n) + a - 1) / a * a;
  void* p = std::aligned_alloc(a, size);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
inline void counted_free(void* p) noexcept {
  if (TCSS_ALLOC_COUNTER_HAS_MALLOC_HOOKS == 0 && p != nullptr) {
    g_free_count.fetch_add(1, std::memory_order_relaxed);
  }
  std::free(p);
}
}  // namespace detail

}  // namespace tcss::test

// NOLINTBEGIN: replacement allocation functions keep the standard's names.
void* operator new(std::size_t n) {
  return tcss::test::detail::counted_alloc(n);
}
void* operator new[](std::size_t n) {
  return tcss::test::detail::counted_alloc(n);
}
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  try {
    return tcss::test::detail::counted_alloc(n);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  try {
    return tcss::test::detail::counted_alloc(n);
  } catch (...) {
    return nullptr;
  }
}
void* operator new(std::size_t n, std::align_val_t a) {
  return tcss::test::detail::counted_aligned_alloc(n, a);
}
void* operator new[](std::size_t n, std::align_val_t a) {
  return tcss::test::detail::counted_aligned_alloc(n, a);
}
void operator delete(void* p) noexcept {
  tcss::test::detail::counted_free(p);
}
void operator delete[](void* p) noexcept {
  tcss::test::detail::counted_free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  tcss::test::detail::counted_free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  tcss::test::detail::counted_free(p);
}
void operator delete(void* p, const std::nothrow_t&) noexcept {
  tcss::test::detail::counted_free(p);
}
void operator delete[](void* p, const std::nothrow_t&) noexcept {
  tcss::test::detail::counted_free(p);
}
void operator delete(void* p, std::align_val_t) noexcept {
  tcss::test::detail::counted_free(p);
}
void operator delete[](void* p, std::align_val_t) noexcept {
  tcss::test::detail::counted_free(p);
}
void operator delete(void* p, std::size_t, std::align_val_t) noexcept {
  tcss::test::detail::counted_free(p);
}
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept {
  tcss::test::detail::counted_free(p);
}
// NOLINTEND

#if TCSS_ALLOC_COUNTER_HAS_MALLOC_HOOKS
extern "C" {
void* __libc_malloc(std::size_t) noexcept;                 // NOLINT
void* __libc_calloc(std::size_t, std::size_t) noexcept;    // NOLINT
void* __libc_realloc(void*, std::size_t) noexcept;         // NOLINT
void* __libc_memalign(std::size_t, std::size_t) noexcept;  // NOLINT
void __libc_free(void*) noexcept;                          // NOLINT

void* malloc(std::size_t n) noexcept {  // NOLINT
  tcss::test::g_alloc_count.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t size) noexcept {  // NOLINT
  tcss::test::g_alloc_count.fetch_add(1, std::memory_order_relaxed);
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t n) noexcept {  // NOLINT
  tcss::test::g_alloc_count.fetch_add(1, std::memory_order_relaxed);
  return __libc_realloc(p, n);
}
void* aligned_alloc(std::size_t alignment, std::size_t n) noexcept {  // NOLINT
  tcss::test::g_alloc_count.fetch_add(1, std::memory_order_relaxed);
  return __libc_memalign(alignment, n);
}
void free(void* p) noexcept {  // NOLINT
  if (p != nullptr) tcss::test::g_free_count.fetch_add(1, std::memory_order_relaxed);
  __libc_free(p);
}
}
#endif

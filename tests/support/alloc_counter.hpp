// Counts heap operations of the whole test binary: replacement global operator new/delete
// (all forms) plus malloc-family hooks via glibc's __libc_* entry points. Include this header
// in exactly ONE translation unit of a test binary; elsewhere include alloc_count.hpp-style
// declarations by declaring `namespace tcss::test { std::size_t alloc_count(); }`.
//
//   const auto before = tcss::test::alloc_count();
//   run_cycles();
//   EXPECT_EQ(tcss::test::alloc_count() - before, 0u);
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <new>

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define TCSS_ALLOC_COUNTER_NO_MALLOC_HOOKS 1  // sanitizers own malloc; count operator new only
#endif

extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void __libc_free(void*);
}

namespace tcss::test {

inline std::atomic<std::size_t> g_allocs{0};
inline std::atomic<std::size_t> g_frees{0};

/// Allocations (new, new[], malloc, calloc, realloc) since the program started.
inline std::size_t alloc_count() noexcept {
  return g_allocs.load(std::memory_order_relaxed);
}
/// Frees (delete, delete[], free with a non-null pointer) since the program started.
inline std::size_t free_count() noexcept {
  return g_frees.load(std::memory_order_relaxed);
}

/// Counts from its construction: allocations() and frees() since then.
class AllocCounter {
 public:
  AllocCounter() noexcept : allocs_(alloc_count()), frees_(free_count()) {}
  [[nodiscard]] long allocations() const noexcept {
    return static_cast<long>(alloc_count() - allocs_);
  }
  [[nodiscard]] long frees() const noexcept { return static_cast<long>(free_count() - frees_); }

 private:
  std::size_t allocs_;
  std::size_t frees_;
};

}  // namespace tcss::test

#ifndef TCSS_ALLOC_COUNTER_NO_MALLOC_HOOKS
extern "C" {
// glibc lets a program interpose malloc and friends; the __libc_* functions are the real ones.
void* malloc(std::size_t n) {
  tcss::test::g_allocs.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t m) {
  tcss::test::g_allocs.fetch_add(1, std::memory_order_relaxed);
  return __libc_calloc(n, m);
}
void* realloc(void* p, std::size_t n) {
  tcss::test::g_allocs.fetch_add(1, std::memory_order_relaxed);
  return __libc_realloc(p, n);
}
void free(void* p) {
  if (p != nullptr) tcss::test::g_frees.fetch_add(1, std::memory_order_relaxed);
  __libc_free(p);
}
}
#define TCSS_COUNTED_MALLOC(n) malloc(n)
#define TCSS_COUNTED_FREE(p) free(p)
#else
#define TCSS_COUNTED_MALLOC(n) \
  (tcss::test::g_allocs.fetch_add(1, std::memory_order_relaxed), std::malloc(n))
#define TCSS_COUNTED_FREE(p)                                                         \
  do {                                                                               \
    if ((p) != nullptr) tcss::test::g_frees.fetch_add(1, std::memory_order_relaxed); \
    std::free(p);                                                                    \
  } while (0)
#endif

void* operator new(std::size_t n) {
  void* p = TCSS_COUNTED_MALLOC(n == 0 ? 1 : n);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
void* operator new[](std::size_t n) {
  return operator new(n);
}
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  return TCSS_COUNTED_MALLOC(n == 0 ? 1 : n);
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  return TCSS_COUNTED_MALLOC(n == 0 ? 1 : n);
}
void* operator new(std::size_t n, std::align_val_t a) {
  tcss::test::g_allocs.fetch_add(1, std::memory_order_relaxed);
  const std::size_t al = static_cast<std::size_t>(a);
  void* p = std::aligned_alloc(al, (n + al - 1) / al * al);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
void* operator new[](std::size_t n, std::align_val_t a) {
  return operator new(n, a);
}
void operator delete(void* p, std::align_val_t) noexcept {
  TCSS_COUNTED_FREE(p);
}
void operator delete[](void* p, std::align_val_t) noexcept {
  TCSS_COUNTED_FREE(p);
}
void operator delete(void* p, std::size_t, std::align_val_t) noexcept {
  TCSS_COUNTED_FREE(p);
}
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept {
  TCSS_COUNTED_FREE(p);
}
void operator delete(void* p) noexcept {
  TCSS_COUNTED_FREE(p);
}
void operator delete[](void* p) noexcept {
  TCSS_COUNTED_FREE(p);
}
void operator delete(void* p, std::size_t) noexcept {
  TCSS_COUNTED_FREE(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  TCSS_COUNTED_FREE(p);
}

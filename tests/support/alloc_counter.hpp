// Heap-operation counter for tests that prove "no allocation on the real-time path".
//
// Include this header in exactly ONE translation unit of a test binary. It replaces the global
// operator new/delete (all forms) and, because Eigen allocates with std::malloc rather than
// new, also malloc/calloc/realloc/free/aligned_alloc/posix_memalign/memalign (forwarding to
// glibc's __libc_* entry points). Every call is counted into one atomic; read it with
// tcss::test::alloc_count() before and after the code under test.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <new>

extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t n, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
void* __libc_memalign(std::size_t align, std::size_t size);
void __libc_free(void* p);
}

namespace tcss::test {

inline std::atomic<std::size_t>& alloc_counter() noexcept {
  static constinit std::atomic<std::size_t> count{0};
  return count;
}

/// Number of global operator new / delete calls so far in this process.
inline std::size_t alloc_count() noexcept {
  return alloc_counter().load();
}

namespace detail {
inline void* counted_alloc(std::size_t size, std::size_t align) {
  alloc_counter().fetch_add(1, std::memory_order_relaxed);
  if (size == 0) size = 1;
  void* p = nullptr;
  if (align <= alignof(std::max_align_t)) {
    p = __libc_malloc(size);
  } else {
    p = __libc_memalign(align, size);
  }
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
inline void counted_free(void* p) noexcept {
  if (p == nullptr) return;
  alloc_counter().fetch_add(1, std::memory_order_relaxed);
  __libc_free(p);
}
}  // namespace detail

}  // namespace tcss::test

// NOLINTBEGIN(misc-new-delete-overloads)
void* operator new(std::size_t size) {
  return tcss::test::detail::counted_alloc(size, alignof(std::max_align_t));
}
void* operator new[](std::size_t size) {
  return tcss::test::detail::counted_alloc(size, alignof(std::max_align_t));
}
void* operator new(std::size_t size, std::align_val_t align) {
  return tcss::test::detail::counted_alloc(size, static_cast<std::size_t>(align));
}
void* operator new[](std::size_t size, std::align_val_t align) {
  return tcss::test::detail::counted_alloc(size, static_cast<std::size_t>(align));
}
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  try {
    return tcss::test::detail::counted_alloc(size, alignof(std::max_align_t));
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept {
  try {
    return tcss::test::detail::counted_alloc(size, alignof(std::max_align_t));
  } catch (...) {
    return nullptr;
  }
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

extern "C" {
void* malloc(std::size_t size) noexcept {
  tcss::test::alloc_counter().fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(size);
}
void* calloc(std::size_t n, std::size_t size) noexcept {
  tcss::test::alloc_counter().fetch_add(1, std::memory_order_relaxed);
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t size) noexcept {
  tcss::test::alloc_counter().fetch_add(1, std::memory_order_relaxed);
  return __libc_realloc(p, size);
}
void free(void* p) noexcept {
  if (p == nullptr) return;
  tcss::test::alloc_counter().fetch_add(1, std::memory_order_relaxed);
  __libc_free(p);
}
void* aligned_alloc(std::size_t align, std::size_t size) noexcept {
  tcss::test::alloc_counter().fetch_add(1, std::memory_order_relaxed);
  return __libc_memalign(align, size);
}
void* memalign(std::size_t align, std::size_t size) noexcept {
  tcss::test::alloc_counter().fetch_add(1, std::memory_order_relaxed);
  return __libc_memalign(align, size);
}
int posix_memalign(void** out, std::size_t align, std::size_t size) noexcept {
  tcss::test::alloc_counter().fetch_add(1, std::memory_order_relaxed);
  void* p = __libc_memalign(align, size);
  if (p == nullptr) return 12;  // ENOMEM
  *out = p;
  return 0;
}
}
// NOLINTEND(misc-new-delete-overloads)

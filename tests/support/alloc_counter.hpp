// Heap-operation counter for tests: replaces the global operator new/delete so that every heap
// allocation made by the process is counted. Include this header in exactly one translation unit
// per test binary (it defines the replacement operators).
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <new>

namespace tcss::test {

inline std::atomic<std::size_t>& alloc_counter_storage() {
  static std::atomic<std::size_t> count{0};
  return count;
}

/// Number of operator new calls so far.
inline std::size_t alloc_count() {
  return alloc_counter_storage().load();
}

}  // namespace tcss::test

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif

void* operator new(std::size_t size) {
  tcss::test::alloc_counter_storage().fetch_add(1);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) {
  return ::operator new(size);
}
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  tcss::test::alloc_counter_storage().fetch_add(1);
  return std::malloc(size == 0 ? 1 : size);
}
void* operator new[](std::size_t size, const std::nothrow_t& tag) noexcept {
  return ::operator new(size, tag);
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete[](void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  std::free(p);
}

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

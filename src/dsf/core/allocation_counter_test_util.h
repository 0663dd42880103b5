// Counts every C++ heap allocation of a test binary, for the tests that a
// hot path allocates nothing once warmed up (docs/design.md §10): it
// replaces the global operator new and delete. Include it in exactly one
// source file of a test binary, and give such tests a binary of their own
// so that the replaced operators see no other test.
#ifndef DSF_CORE_ALLOCATION_COUNTER_TEST_UTIL_H_
#define DSF_CORE_ALLOCATION_COUNTER_TEST_UTIL_H_

#include <atomic>
#include <cstdlib>
#include <new>

namespace dsf::testing {

// Calls of operator new, and of operator delete on non-null pointers, so far.
inline std::atomic<long> heap_allocations{0};
inline std::atomic<long> heap_frees{0};

}  // namespace dsf::testing

// GCC 12 misreads the replaced operator new as a mismatch with free.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

void* operator new(std::size_t size) {
  dsf::testing::heap_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept {
  if (p != nullptr) {
    dsf::testing::heap_frees.fetch_add(1, std::memory_order_relaxed);
  }
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept { operator delete(p); }

#endif  // DSF_CORE_ALLOCATION_COUNTER_TEST_UTIL_H_

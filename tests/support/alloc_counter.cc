#include "alloc_counter.h"

#include <atomic>
#include <cstdlib>
#include <new>

// GCC pairs the replaced operator delete with inlined library allocations and warns; the pair
// here is malloc/free throughout.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif

namespace {
std::atomic<long> g_allocs{0};
}  // namespace

void* operator new(std::size_t n) {
  ++g_allocs;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}

namespace fast::core::testing {

long AllocationCount() {
  return g_allocs.load();
}

}  // namespace fast::core::testing

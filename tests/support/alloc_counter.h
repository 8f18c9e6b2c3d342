// Test support (tests/support, never installed): counts heap allocations through operator new, for
// tests that assert a loop allocates nothing. Linking FAST::alloc_counter replaces the global
// operator new/delete of the test binary.
#pragma once

namespace fast::core::testing {

// operator new calls so far in this process.
long AllocationCount();

}  // namespace fast::core::testing

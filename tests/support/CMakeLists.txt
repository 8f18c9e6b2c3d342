# Test support: helpers shared by the tests (and by the benchmarks that need one), never installed
# (no fast_layer, no install rule). Their headers are included by bare name ("test_models.h"):
# fast_test_support puts this folder on the include path, and every fast_test links it through
# fast_gtest_main.
add_library(fast_test_support INTERFACE)
target_include_directories(fast_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})

# Random trees and chains for tests and benchmarks.
add_library(fast_dynamics_testing STATIC test_models.cc)
add_library(FAST::dynamics_testing ALIAS fast_dynamics_testing)
target_link_libraries(fast_dynamics_testing PUBLIC FAST::dynamics fast_test_support PRIVATE fast_warnings)

# Allocation counting for the "allocates nothing" tests (replaces the binary's operator new).
add_library(fast_alloc_counter STATIC alloc_counter.cc)
add_library(FAST::alloc_counter ALIAS fast_alloc_counter)
target_link_libraries(fast_alloc_counter PUBLIC fast_test_support PRIVATE fast_warnings)

if(FAST_BUILD_TESTS)
  # The main of every fast_test executable (cmake/FastTargets.cmake): a failed fixture fails its
  # tests, exit status 77 when every selected test was skipped.
  add_library(fast_gtest_main STATIC gtest_main.cc)
  target_link_libraries(fast_gtest_main PUBLIC GTest::gtest fast_test_support PRIVATE fast_warnings)
endif()

# bench_dynamics: FAST forward dynamics and one RK4 step, side by side with Simbody 3.7.
find_package(Simbody REQUIRED)
if(NOT TARGET fast_simbody_mirror)
  # Tests off: the mirror library still comes from tests/simbody (its test is skipped there).
  add_subdirectory(${PROJECT_SOURCE_DIR}/tests/simbody ${CMAKE_BINARY_DIR}/tests/simbody)
endif()
add_executable(bench_dynamics bench_dynamics.cc)
target_link_libraries(bench_dynamics PRIVATE fast_simbody_mirror FAST::integrate FAST::dynamics
                                             benchmark::benchmark fast_warnings)

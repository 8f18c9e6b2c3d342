# Ready-scenario benchmark: `bench_scenarios --json bench/results/scenarios.json`: the
# real-time factor and wall time of whole `fast run` runs of the shipped scenarios.
add_executable(bench_scenarios bench_scenarios.cc)
target_link_libraries(bench_scenarios PRIVATE fmt::fmt fast_warnings)
target_compile_definitions(bench_scenarios PRIVATE FAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                   FAST_EXECUTABLE="$<TARGET_FILE:fast>")
add_dependencies(bench_scenarios fast)
# The fct-ppc.yaml row runs the PowerPC flight software: build it with the benchmark when it can be.
if(TARGET fsw_ppc)
  add_dependencies(bench_scenarios fsw_ppc)
endif()
target_include_directories(bench_scenarios PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)

# Real-time tick quality: `bench_realtime --json bench/results/realtime.json`; then distributed real
# time through `fast run --mode realtime --processes` (fct.yaml, formation5.yaml, formation8.yaml here)
# and over DDS across network namespaces (tests/support/network_namespace.h; as root).
add_executable(bench_realtime bench_realtime.cc)
target_include_directories(bench_realtime PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(bench_realtime PRIVATE FAST::spacecraft fast_test_support fast_warnings)
# The distributed rows run the build's `fast` on the repository's scenarios.
target_compile_definitions(bench_realtime PRIVATE FAST_EXECUTABLE="$<TARGET_FILE:fast>"
                                                  FAST_SCENARIOS="${PROJECT_SOURCE_DIR}/scenarios"
                                                  BENCH_REALTIME_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
add_dependencies(bench_realtime fast)

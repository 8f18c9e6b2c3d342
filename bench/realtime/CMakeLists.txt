# Real-time tick quality: `bench_realtime --json bench/results/realtime.json`.
add_executable(bench_realtime bench_realtime.cc)
target_include_directories(bench_realtime PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(bench_realtime PRIVATE FAST::spacecraft fast_warnings)

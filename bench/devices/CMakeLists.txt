# Device benchmark: `bench_devices --json bench/results/devices.json` (scripts/bench devices).
add_executable(bench_devices bench_devices.cc)
target_link_libraries(bench_devices PRIVATE FAST::devices benchmark::benchmark fast_warnings)

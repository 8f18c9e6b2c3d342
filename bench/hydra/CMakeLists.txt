# HYDRA benchmark: `bench_hydra --json bench/results/hydra.json`.
add_executable(bench_hydra bench_hydra.cc)
target_link_libraries(bench_hydra PRIVATE FAST::hydra fast_test_support fast_warnings)  # network_namespace.h

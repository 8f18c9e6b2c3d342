# Lockstep speed: `bench_lockstep --json bench/results/lockstep.json`; across processes
# `bench_lockstep --processes 3` (HYDRA).
add_executable(bench_lockstep bench_lockstep.cc)
target_include_directories(bench_lockstep PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(bench_lockstep PRIVATE FAST::spacecraft FAST::spacecraft_hydra FAST::hydra fast_warnings)

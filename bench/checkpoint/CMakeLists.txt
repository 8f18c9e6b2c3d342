# Checkpoint cost: `bench_checkpoint --json bench/results/checkpoint.json`: the size, write and read
# time of a checkpoint of fct.yaml and of a 100-spacecraft formation, and fct.yaml's speed with
# `--checkpoint-every 60` against without.
add_executable(bench_checkpoint bench_checkpoint.cc)
target_include_directories(bench_checkpoint PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(bench_checkpoint PRIVATE FAST::run FAST::scenario fmt::fmt fast_warnings)
target_compile_definitions(bench_checkpoint PRIVATE FAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                    FAST_EXECUTABLE="$<TARGET_FILE:fast>")
add_dependencies(bench_checkpoint fast)

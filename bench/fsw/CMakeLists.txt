# Flight-software interface benchmark: `bench_fsw --json bench/results/fsw.json`.
add_executable(bench_fsw bench_fsw.cc)
target_link_libraries(bench_fsw PRIVATE FAST::rmem fsw_app_rate_damping fast_warnings)
target_compile_definitions(bench_fsw PRIVATE FAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             FSW_RATE_DAMPING="$<TARGET_FILE:rate_damping>")
add_dependencies(bench_fsw rate_damping)
# The -ppc rows: rate_damping from the PowerPC build under qemu-ppc (cmake/FswPpc.cmake).
if(FAST_FSW_PPC)
  target_compile_definitions(bench_fsw PRIVATE FAST_FSW_PPC_BUILT=1 FAST_FSW_PPC_PROGRAM="${FAST_FSW_PPC_PROGRAM}"
                                               FAST_QEMU_PPC="${FAST_QEMU_PPC_PATH}")
  add_dependencies(bench_fsw fsw_ppc)
else()
  target_compile_definitions(bench_fsw PRIVATE FAST_FSW_PPC_BUILT=0 FAST_FSW_PPC_PROGRAM="" FAST_QEMU_PPC="")
endif()

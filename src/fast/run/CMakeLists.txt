find_package(yaml-cpp REQUIRED)
fast_layer(run SOURCES run.cc simulation.cc fsw_hosting.cc processes.cc checkpoint.cc checkpointing.cc live_feed.cc
           DEPS FAST::scenario FAST::telemetry FAST::telemetry_hdf5 FAST::spacecraft FAST::spacecraft_rmem
                FAST::spacecraft_hydra FAST::hydra FAST::rmem fmt::fmt NO_INSTALL)
# Flight software run as threads comes from the build's registry (fsw/apps/fsw_registry.h); part
# files (processes.h) are read with yaml-cpp.
target_link_libraries(fast_run PRIVATE fsw_registry yaml-cpp)
target_compile_definitions(fast_run PRIVATE FAST_INTERFACES_DIR="${PROJECT_SOURCE_DIR}/interfaces")
# fsw: {arch: ppc}: the build's PowerPC flight software and qemu-ppc (cmake/FswPpc.cmake).
if(FAST_FSW_PPC)
  set(_fsw_ppc_built 1)
else()
  set(_fsw_ppc_built 0)
endif()
set_property(SOURCE fsw_hosting.cc APPEND PROPERTY COMPILE_DEFINITIONS
             FAST_FSW_PPC_PROGRAM="${FAST_FSW_PPC_PROGRAM}" FAST_FSW_PPC_BUILT=${_fsw_ppc_built}
             FAST_QEMU_PPC="${FAST_QEMU_PPC_PATH}")
fast_test(run_test SOURCES run_test.cc DEPS FAST::run)
if(TARGET run_test)
  target_compile_definitions(run_test PRIVATE FAST_RUN_TESTDATA="${CMAKE_CURRENT_SOURCE_DIR}/testdata"
                                              FAST_EXECUTABLE="$<TARGET_FILE:fast>")
  add_dependencies(run_test fast)
endif()
# One process per spacecraft (fast run --processes, fast spacecraft; processes.h).
fast_test(processes_test SOURCES processes_test.cc DEPS FAST::run LABELS "xproc;integration")
if(TARGET processes_test)
  target_compile_definitions(processes_test PRIVATE FAST_RUN_TESTDATA="${CMAKE_CURRENT_SOURCE_DIR}/testdata"
                                                    FAST_EXECUTABLE="$<TARGET_FILE:fast>")
  add_dependencies(processes_test fast)
endif()
# The live view's copies of running spacecraft (live_feed.h).
fast_test(live_feed_test SOURCES live_feed_test.cc DEPS FAST::run FAST::hydra LABELS "concurrent")
if(TARGET live_feed_test)
  target_compile_definitions(live_feed_test PRIVATE FAST_RUN_TESTDATA="${CMAKE_CURRENT_SOURCE_DIR}/testdata")
endif()
# Clean-up after kills (docs/reliability.md): a run killed by SIGKILL takes its flight-software
# processes (native and qemu-ppc) with it, and the next run removes its reflective-memory blocks.
fast_test(kill_cleanup_test SOURCES kill_cleanup_test.cc DEPS FAST::run LABELS "xproc;integration")
if(TARGET kill_cleanup_test)
  target_compile_definitions(kill_cleanup_test PRIVATE FAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                       FAST_EXECUTABLE="$<TARGET_FILE:fast>"
                                                       FAST_FSW_PPC_BUILT=${_fsw_ppc_built})
  add_dependencies(kill_cleanup_test fast)
  if(FAST_FSW_PPC)
    add_dependencies(kill_cleanup_test fsw_ppc)
  endif()
endif()

fast_layer(run SOURCES run.cc fsw_hosting.cc
           DEPS FAST::scenario FAST::telemetry FAST::spacecraft FAST::spacecraft_rmem FAST::rmem fmt::fmt NO_INSTALL)
# Flight software run as threads comes from the build's registry (fsw/apps/fsw_registry.h).
target_link_libraries(fast_run PRIVATE fsw_registry)
target_compile_definitions(fast_run PRIVATE FAST_INTERFACES_DIR="${PROJECT_SOURCE_DIR}/interfaces")
fast_test(run_test SOURCES run_test.cc DEPS FAST::run)
if(TARGET run_test)
  target_compile_definitions(run_test PRIVATE FAST_RUN_TESTDATA="${CMAKE_CURRENT_SOURCE_DIR}/testdata"
                                              FAST_EXECUTABLE="$<TARGET_FILE:fast>")
  add_dependencies(run_test fast)
endif()

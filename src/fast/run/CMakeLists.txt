fast_layer(run SOURCES run.cc DEPS FAST::scenario FAST::telemetry FAST::spacecraft fmt::fmt)
fast_test(run_test SOURCES run_test.cc DEPS FAST::run)
target_compile_definitions(run_test PRIVATE FAST_RUN_TESTDATA="${CMAKE_CURRENT_SOURCE_DIR}/testdata")

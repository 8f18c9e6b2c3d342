# Multi-process HYDRA tests; added from src/fast/hydra/CMakeLists.txt.
if(NOT FAST_BUILD_TESTS)
  return()
endif()
find_package(CLI11 REQUIRED)
# hydra_peer: the `fast` server/hydra-demo/hydra-ctl commands plus raw DDS ends, for the tests.
add_executable(hydra_peer hydra_peer.cc ${PROJECT_SOURCE_DIR}/apps/fast/server_command.cc)
target_include_directories(hydra_peer PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(hydra_peer PRIVATE FAST::hydra CLI11::CLI11 fast_warnings)

fast_test(hydra_multiprocess_test SOURCES multiprocess_test.cc DEPS FAST::hydra LABELS hydra integration concurrent)
target_compile_definitions(hydra_multiprocess_test PRIVATE HYDRA_PEER="$<TARGET_FILE:hydra_peer>")
add_dependencies(hydra_multiprocess_test hydra_peer)
_fast_test_stage_record("fast;concurrent" hydra_peer)

find_package(yaml-cpp REQUIRED)

fast_layer(scenario SOURCES reader.cc device_spec.cc vehicle.cc scenario.cc resolved.cc wiring.cc
           DEPS FAST::sclk FAST::devices FAST::spacecraft fmt::fmt)
target_link_libraries(fast_scenario PRIVATE yaml-cpp)

fast_test(scenario_test SOURCES scenario_test.cc DEPS FAST::scenario yaml-cpp fmt::fmt LABELS scenario)
if(TARGET scenario_test)
  target_compile_definitions(scenario_test PRIVATE FAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

# A device of one's own, built out of tree against the installed FAST package, and a scenario that
# names it:
#   cmake -S examples/custom-device -B build/custom-device -DCMAKE_PREFIX_PATH=<FAST install prefix>
#   build/custom-device/custom_device_demo [scenario.yaml]
cmake_minimum_required(VERSION 3.25)
project(fast_custom_device LANGUAGES CXX)

# FAST::scenario (the YAML loader, with its yaml-cpp) and FAST::spacecraft (executive, formation)
# bring the layers below them (devices, dynamics, ...).
find_package(FAST 0.1 REQUIRED COMPONENTS devices scenario spacecraft)

add_executable(custom_device_demo main.cc sun_sensor.cc sun_sensor_kind.cc)
target_link_libraries(custom_device_demo PRIVATE FAST::scenario FAST::spacecraft)  # C++20 comes with them
# Without an argument the program runs the scenario.yaml of this directory.
target_compile_definitions(custom_device_demo PRIVATE FAST_EXAMPLE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(custom_device_demo PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion)
endif()

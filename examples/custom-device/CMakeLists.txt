# A device of one's own, built out of tree against the installed FAST package:
#   cmake -S examples/custom-device -B build/custom-device -DCMAKE_PREFIX_PATH=<FAST install prefix>
cmake_minimum_required(VERSION 3.25)
project(fast_custom_device LANGUAGES CXX)

find_package(FAST 0.1 REQUIRED COMPONENTS devices)

add_executable(custom_device_demo main.cc sun_sensor.cc)
target_link_libraries(custom_device_demo PRIVATE FAST::devices)  # C++20 comes with the target
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(custom_device_demo PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion)
endif()

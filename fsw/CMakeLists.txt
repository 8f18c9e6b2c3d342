# Flight software (issue 6, DESIGN.md section 5): the HAL and the flight-software programs. C11,
# linked against the HAL and the generated register headers only: no target here links a FAST::
# layer or has src/ on its include path, and fsw_no_simulator_headers fails if any file under
# fsw/ includes a simulator header.
if(NOT TARGET fast_rmem_gen)
  message(FATAL_ERROR "fsw/ needs the register-header generator (src/fast/rmem)")
endif()

add_library(fsw_warnings INTERFACE)
target_compile_options(fsw_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion
                                              -Wstrict-prototypes -Wmissing-prototypes)
if(FAST_WERROR)
  target_compile_options(fsw_warnings INTERFACE -Werror)
endif()

# fsw_c_target(TARGET): C11 without extensions (the HAL defines _GNU_SOURCE where it needs Linux).
function(fsw_c_target t)
  set_target_properties(${t} PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
  target_link_libraries(${t} PRIVATE fsw_warnings)
endfunction()

add_library(fsw_hal STATIC hal/fsw_hal.c)
target_include_directories(fsw_hal PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/hal)
fsw_c_target(fsw_hal)

# fsw_app(NAME SOURCES ... INTERFACES ...): a flight-software program built twice from the same
# sources: the executable fsw/apps/NAME (FSW_APP_STANDALONE adds its main) and the library
# fsw_app_NAME the simulator links to run it as a thread (entry point NAME_main).
function(fsw_app name)
  cmake_parse_arguments(A "" "" "SOURCES;INTERFACES" ${ARGN})
  list(TRANSFORM A_INTERFACES PREPEND fsw_iface_ OUTPUT_VARIABLE ifaces)
  add_library(fsw_app_${name} STATIC ${A_SOURCES})
  target_link_libraries(fsw_app_${name} PUBLIC fsw_hal ${ifaces})
  fsw_c_target(fsw_app_${name})
  target_include_directories(fsw_app_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/apps)
  add_executable(${name} ${A_SOURCES})
  target_compile_definitions(${name} PRIVATE FSW_APP_STANDALONE)
  target_link_libraries(${name} PRIVATE fsw_hal ${ifaces})
  fsw_c_target(${name})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/apps)
endfunction()

fsw_app(rate_damping SOURCES apps/rate_damping.c INTERFACES fct_robot tpf test_rig)

if(FAST_BUILD_TESTS)
  # Every file under fsw/ (fixtures aside) is scanned for simulator includes; the scan itself is
  # shown to catch one on a fixture.
  add_test(NAME fsw_no_simulator_headers
           COMMAND ${CMAKE_COMMAND} -DROOT=${CMAKE_CURRENT_SOURCE_DIR} -DSIMULATOR=${PROJECT_SOURCE_DIR}/src
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/check_includes.cmake)
  add_test(NAME fsw_include_check_catches_a_simulator_header
           COMMAND ${CMAKE_COMMAND} -DROOT=${CMAKE_CURRENT_SOURCE_DIR}/tests/fixtures -DSIMULATOR=${PROJECT_SOURCE_DIR}/src
                   -DFIXTURES=1 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_includes.cmake)
  set_tests_properties(fsw_include_check_catches_a_simulator_header PROPERTIES
                       PASS_REGULAR_EXPRESSION "bad_include.c:3: includes simulator header 'fast/core/error.h'")
  set_tests_properties(fsw_no_simulator_headers fsw_include_check_catches_a_simulator_header PROPERTIES LABELS fsw)
endif()

# Flight software (DESIGN.md section 5): the HAL and the flight-software programs. C11,
# linked against the HAL and the generated register headers only: no target here links a FAST::
# layer or has src/ on its include path, and fsw_no_simulator_headers fails if any file under
# fsw/ includes a simulator header.
#
# Built twice from the same sources: for the host, as part of the FAST build, and for
# the flight processor, 32-bit big-endian PowerPC, as a project of its own (this file as the
# top-level CMakeLists.txt, from cmake/FswPpc.cmake with the toolchain cmake/powerpc-linux-gnu.cmake:
# FSW_CROSS), given the host build's generated register headers (FSW_GENERATED_DIR). Floating point
# is the same on both: IEEE double, every operation rounded once (-ffp-contract=off, no fast-math,
# FLT_EVAL_METHOD 0) and the transcendental functions of hal/fsw_math.h.
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  cmake_minimum_required(VERSION 3.25)
  project(FAST_FSW LANGUAGES C)
  set(FSW_CROSS ON)
  option(FAST_WERROR "Treat warnings as errors" OFF)
  set(FSW_GENERATED_DIR "" CACHE PATH "The host build's generated register headers (<name>_rmem.h)")
  set(FSW_INTERFACES_DIR "" CACHE PATH "interfaces/ (one fsw_iface_<name> per file)")
  if(NOT FSW_GENERATED_DIR OR NOT FSW_INTERFACES_DIR)
    message(FATAL_ERROR "fsw/ as a project of its own needs -DFSW_GENERATED_DIR and -DFSW_INTERFACES_DIR "
                        "(cmake/FswPpc.cmake passes them)")
  endif()
  file(GLOB _fsw_ifaces ${FSW_INTERFACES_DIR}/*.yaml)
  foreach(_y IN LISTS _fsw_ifaces)
    get_filename_component(_n ${_y} NAME_WE)
    add_library(fsw_iface_${_n} INTERFACE)
    target_include_directories(fsw_iface_${_n} INTERFACE ${FSW_GENERATED_DIR})
  endforeach()
else()
  set(FSW_CROSS OFF)
  if(NOT TARGET fast_rmem_gen)
    message(FATAL_ERROR "fsw/ needs the register-header generator (src/fast/rmem)")
  endif()
endif()

add_library(fsw_warnings INTERFACE)
target_compile_options(fsw_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion
                                              -Wstrict-prototypes -Wmissing-prototypes)
# The floating-point settings of every flight-software file, host and PowerPC alike: no
# contraction into fused multiply-add (x86-64 has FMA on CPUs built with it, PowerPC always) and
# no fast-math; with fsw_math.h this gives the same bits on both (README, "Flight software on PowerPC").
add_library(fsw_fp INTERFACE)
target_compile_options(fsw_fp INTERFACE -ffp-contract=off -fno-fast-math)
if(FAST_WERROR)
  target_compile_options(fsw_warnings INTERFACE -Werror)
endif()

# fsw_c_target(TARGET): C11 without extensions (the HAL defines _GNU_SOURCE where it needs Linux).
function(fsw_c_target t)
  set_target_properties(${t} PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
  target_link_libraries(${t} PRIVATE fsw_warnings fsw_fp)
endfunction()

add_library(fsw_hal STATIC hal/fsw_hal.c hal/fsw_math.c)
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
  set_property(GLOBAL APPEND PROPERTY FSW_APPS ${name})
endfunction()

fsw_app(rate_damping SOURCES apps/rate_damping.c INTERFACES fct_robot tpf test_rig)
# Programs in folders of their own: fsw/apps/<name>/CMakeLists.txt calls fsw_app.
# FSW_APPS_EXCLUDE leaves named folders out (a program being written in a shared tree).
set(FSW_APPS_EXCLUDE "" CACHE STRING "fsw/apps/<name> folders to leave out of the build")
file(GLOB _fsw_app_dirs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/apps/*/CMakeLists.txt)
foreach(_f IN LISTS _fsw_app_dirs)
  get_filename_component(_d ${_f} DIRECTORY)
  get_filename_component(_n ${_d} NAME)
  if(NOT _n IN_LIST FSW_APPS_EXCLUDE)
    add_subdirectory(${_d})
  endif()
endforeach()

# The registry of every program above (fsw_registry.h), so a simulator or `fast fsw` can run one by
# name as a thread of its own process: a generated C table of the entry points.
get_property(_apps GLOBAL PROPERTY FSW_APPS)
set(_decl "")
set(_rows "")
foreach(_a IN LISTS _apps)
  string(APPEND _decl "int ${_a}_main(int argc, char** argv);\n")
  string(APPEND _rows "    {\"${_a}\", ${_a}_main},\n")
endforeach()
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/fsw_registry.c CONTENT
"/* Generated by fsw/CMakeLists.txt: every flight-software program of the build. */
#include <string.h>

#include \"fsw_registry.h\"

${_decl}
static const struct {
  const char* name;
  fsw_entry entry;
} kPrograms[] = {
${_rows}};

fsw_entry fsw_find_program(const char* name) {
  unsigned i;
  for (i = 0; i < sizeof kPrograms / sizeof kPrograms[0]; ++i)
    if (strcmp(kPrograms[i].name, name) == 0) return kPrograms[i].entry;
  return 0;
}

const char* fsw_program_name(unsigned i) {
  return i < sizeof kPrograms / sizeof kPrograms[0] ? kPrograms[i].name : 0;
}
" @ONLY)
add_library(fsw_registry STATIC ${CMAKE_CURRENT_BINARY_DIR}/fsw_registry.c)
target_include_directories(fsw_registry PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/apps)
list(TRANSFORM _apps PREPEND fsw_app_ OUTPUT_VARIABLE _app_libs)
target_link_libraries(fsw_registry PUBLIC ${_app_libs})
fsw_c_target(fsw_registry)

# The flight software's halves of the byte-order and math tests, on both builds (the host ones are
# run by ctest below and src/fast/rmem/ppc_test.cc, the PowerPC ones under qemu-ppc).
add_executable(fsw_byte_order tests/fsw_byte_order.c)
target_link_libraries(fsw_byte_order PRIVATE fsw_hal fsw_iface_test_rig)
fsw_c_target(fsw_byte_order)
add_executable(fsw_math_test tests/fsw_math_test.c)
target_link_libraries(fsw_math_test PRIVATE fsw_hal m)
fsw_c_target(fsw_math_test)
# The critical-data-store test program (src/fast/rmem/cds_test.cc, cds_ppc_test.cc), on both
# builds: a library the host tests run as a thread, an executable they start as a process (the
# PowerPC one under qemu-ppc). Not a flight program: it stays out of the registry.
add_library(fsw_cds_probe STATIC tests/cds_probe.c)
target_link_libraries(fsw_cds_probe PUBLIC fsw_hal fsw_iface_test_rig)
target_include_directories(fsw_cds_probe PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/apps)
fsw_c_target(fsw_cds_probe)
add_executable(cds_probe tests/cds_probe.c)
target_compile_definitions(cds_probe PRIVATE FSW_APP_STANDALONE)
target_link_libraries(cds_probe PRIVATE fsw_hal fsw_iface_test_rig)
target_include_directories(cds_probe PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/apps)
fsw_c_target(cds_probe)

if(FSW_CROSS)
  # fsw-ppc PROGRAM ARGS...: every program above in one static binary (fsw_programs.c).
  add_executable(fsw-ppc fsw_programs.c)
  target_link_libraries(fsw-ppc PRIVATE fsw_registry)
  fsw_c_target(fsw-ppc)
  set_target_properties(fsw-ppc fsw_byte_order fsw_math_test cds_probe PROPERTIES RUNTIME_OUTPUT_DIRECTORY
                                                                                  ${CMAKE_BINARY_DIR})
  return()
endif()

# The PowerPC build of this folder (cmake/FswPpc.cmake; nothing when the cross compiler is absent).
fsw_ppc_build()

if(FAST_BUILD_TESTS)
  # fsw_math against the C library (2 ulp), and the same bits from the PowerPC build under qemu-ppc.
  add_test(NAME fsw_math_test COMMAND fsw_math_test)
  add_test(NAME fsw_math_same_bits_on_powerpc
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/same_bits.sh $<TARGET_FILE:fsw_math_test>
                   ${FAST_FSW_PPC_DIR}/fsw_math_test "${FAST_QEMU_PPC_PATH}")
  fast_test_properties(fsw_math_test LABELS fsw TIMEOUT 60 TARGETS fsw_math_test)
  # Exit 77, a skip, only without the PowerPC build or qemu-ppc (a configure error under FAST_REQUIRE_ALL).
  fast_test_properties(fsw_math_same_bits_on_powerpc LABELS fsw ppc TIMEOUT 120 TARGETS fsw_math_test
                       PROPERTIES SKIP_RETURN_CODE 77)
  if(FAST_FSW_PPC)
    _fast_test_stage_record("fast" fsw_ppc)
  endif()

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
  fast_test_properties(fsw_no_simulator_headers fsw_include_check_catches_a_simulator_header LABELS fsw TIMEOUT 60)
endif()

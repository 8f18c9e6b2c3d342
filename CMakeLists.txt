cmake_minimum_required(VERSION 3.25)
project(FAST VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

option(FAST_WERROR "Treat warnings as errors" OFF)
option(FAST_BUILD_TESTS "Build the tests" ON)
option(FAST_BUILD_BENCH "Build the benchmarks" ON)
set(FAST_SANITIZE "" CACHE STRING "Sanitizers: empty, 'address;undefined' or 'thread'")
# Under CI (CI=true in the environment, as CI services and .ci/run set it) every optional part is
# required: a missing tool fails the configure, naming its package, instead of leaving its tests out.
if("$ENV{CI}" MATCHES "^([Tt][Rr][Uu][Ee]|1|[Yy][Ee][Ss]|ON|on)$")
  set(_fast_require_all_default ON)
else()
  set(_fast_require_all_default OFF)
endif()
option(FAST_REQUIRE_ALL "Fail the configure when an optional part (viewer page, browser tests, PowerPC flight software, fuzzer) cannot be built"
       ${_fast_require_all_default})

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()

add_library(fast_warnings INTERFACE)
target_compile_options(fast_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
                                               -Wold-style-cast -Wconversion -Wno-sign-conversion)
if(FAST_WERROR)
  target_compile_options(fast_warnings INTERFACE -Werror)
  # GCC 12 at -O3 reports library code (std::string, std::vector copies inlined into ours) under
  # these flow-sensitive warnings where nothing overflows (GCC bugs 105329, 105651, 107852); three
  # such reports broke the release build (-O3) while the dev build (-O2) was clean. They stay
  # warnings there, not errors.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    foreach(_w restrict stringop-overflow array-bounds)
      target_compile_options(fast_warnings INTERFACE $<$<CONFIG:Release>:-Wno-error=${_w}>)
    endforeach()
  endif()
endif()
if(FAST_SANITIZE)
  string(REPLACE ";" "," _san "${FAST_SANITIZE}")
  add_compile_options(-fsanitize=${_san} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${_san})
  # GCC's flow-sensitive warnings see the sanitizers' instrumentation (its manual warns of false
  # positives): at -O1 with ASan, Eigen's own aliasing check reads as maybe-uninitialized. The dev
  # build keeps that warning an error.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    target_compile_options(fast_warnings INTERFACE -Wno-maybe-uninitialized)
  endif()
  # GCC warns (-Wtsan) that ThreadSanitizer does not model atomic_thread_fence: the reflective
  # memory (src/fast/rmem/memory.cc) and the HAL (fsw/hal/fsw_hal.c) order their seqlocks and
  # wake-up flags with fences. Every word they share is an atomic access, so TSan still sees each
  # one; it may miss an ordering a fence alone provides. A warning here, not an error.
  if("thread" IN_LIST FAST_SANITIZE AND CMAKE_C_COMPILER_ID STREQUAL "GNU")
    add_compile_options(-Wno-error=tsan)
  endif()
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(SUNDIALS 6 REQUIRED COMPONENTS cvode nvecserial sunlinsoldense sunmatrixdense sunnonlinsolfixedpoint)
find_package(fmt REQUIRED)
find_package(CLI11 REQUIRED)

if(FAST_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()

include(cmake/FastTargets.cmake)
# The flight software's PowerPC build: found here, made by fsw/ (fsw_ppc_build).
include(cmake/FswPpc.cmake)

# The viewer page: web/ bundled into viewer.html by Node.js (target fast_web).
add_subdirectory(web)
# The test helpers (tests/support): the gtest main, the allocation counter, test models. The
# benchmarks use some of them too; nothing there is installed.
if(FAST_BUILD_TESTS OR FAST_BUILD_BENCH)
  add_subdirectory(tests/support)
endif()
add_subdirectory(src/fast)
add_subdirectory(fsw)
add_subdirectory(apps)
if(FAST_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(FAST_BUILD_BENCH)
  add_subdirectory(bench)
endif()
# tests-fast and tests-concurrent: what the sanitizer stages of scripts/test build.
fast_test_stage_targets()

# The installed CMake package, find_package(FAST): every layer defined above that can be exported.
fast_install_package()

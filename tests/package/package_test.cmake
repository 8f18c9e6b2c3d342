# Run by the CTest test package_custom_device (tests/package/CMakeLists.txt) as cmake -P, with
# FAST_BUILD_DIR, WORK_DIR, EXAMPLE_DIR, GENERATOR, MAKE_PROGRAM, CXX_COMPILER and BUILD_TYPE.
# Every step must succeed; the first that fails fails the test with its output. The steps: install,
# check what was installed, configure the example out of tree, build it, run its scenario (its own
# checks must pass), and run it on a copy of the scenario whose vehicle file has an unknown key in
# the sun sensor's entry (it must fail with exactly the FILE:LINE:COL error).
cmake_minimum_required(VERSION 3.25)

set(prefix ${WORK_DIR}/prefix)
set(build ${WORK_DIR}/custom-device)
file(REMOVE_RECURSE ${WORK_DIR})  # nothing left over from an earlier run
file(MAKE_DIRECTORY ${WORK_DIR})

function(step name)
  string(TIMESTAMP t0 "%s")
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  string(TIMESTAMP t1 "%s")
  math(EXPR dt "${t1} - ${t0}")
  if(NOT rc EQUAL 0)
    message("${out}\n${err}")
    message(FATAL_ERROR "package test: ${name} failed (${rc}): ${ARGN}")
  endif()
  message(STATUS "package test: ${name} ok (${dt} s)")
  set(step_output "${out}" PARENT_SCOPE)
endfunction()

set(config_args)
if(BUILD_TYPE)
  set(config_args --config ${BUILD_TYPE})
endif()
step("install" ${CMAKE_COMMAND} --install ${FAST_BUILD_DIR} --prefix ${prefix} ${config_args})
foreach(f lib/cmake/FAST/FASTConfig.cmake lib/cmake/FAST/FASTConfigVersion.cmake
          lib/cmake/FAST/FASTTargets.cmake include/fast/devices/device.h include/fast/core/error.h
          include/fast/scenario/scenario.h include/fast/scenario/device_spec.h
          include/fast/spacecraft/formation.h)
  if(NOT EXISTS ${prefix}/${f})
    message(FATAL_ERROR "package test: the install has no ${f}")
  endif()
endforeach()
# No internal header, no test helper: nothing named *test* or *internal.h, and no file named as one
# in tests/support (the test helpers, whatever their name) anywhere in the install.
file(GLOB_RECURSE private_files RELATIVE ${prefix} ${prefix}/include/*internal.h ${prefix}/*test*)
file(GLOB test_support RELATIVE ${CMAKE_CURRENT_LIST_DIR}/../support ${CMAKE_CURRENT_LIST_DIR}/../support/*)
list(REMOVE_ITEM test_support CMakeLists.txt)
if(NOT test_support)
  message(FATAL_ERROR "package test: found no test helper in tests/support to look for")
endif()
foreach(name IN LISTS test_support)
  file(GLOB_RECURSE found RELATIVE ${prefix} ${prefix}/*/${name})
  list(APPEND private_files ${found})
endforeach()
if(private_files)
  list(JOIN private_files ", " private_files)
  message(FATAL_ERROR "package test: the install has test or internal files: ${private_files}")
endif()
file(READ ${prefix}/lib/cmake/FAST/FASTTargets.cmake targets)
if(targets MATCHES "fast_warnings|${FAST_BUILD_DIR}")
  message(FATAL_ERROR "package test: FASTTargets.cmake refers to the build tree or fast_warnings")
endif()
if(targets MATCHES "fast_test_support|alloc_counter|dynamics_testing|gtest_main")
  message(FATAL_ERROR "package test: FASTTargets.cmake exports a test helper target")
endif()
file(READ ${prefix}/lib/cmake/FAST/FASTConfig.cmake config)
if(NOT config MATCHES "set\\(_fast_packages [^)]*yaml-cpp" OR NOT config MATCHES "find_dependency\\(yaml-cpp\\)")
  message(FATAL_ERROR "package test: FASTConfig.cmake does not find yaml-cpp for FAST::scenario")
endif()

# Out of tree: only the prefix on the search path, no package registry, warnings are errors.
step("configure" ${CMAKE_COMMAND} -S ${EXAMPLE_DIR} -B ${build} -G ${GENERATOR}
     -DCMAKE_MAKE_PROGRAM=${MAKE_PROGRAM} -DCMAKE_CXX_COMPILER=${CXX_COMPILER}
     -DCMAKE_BUILD_TYPE=${BUILD_TYPE} -DCMAKE_PREFIX_PATH=${prefix}
     -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF -DCMAKE_COMPILE_WARNING_AS_ERROR=ON)
file(STRINGS ${build}/CMakeCache.txt fast_dir REGEX "^FAST_DIR:")
if(NOT fast_dir STREQUAL "FAST_DIR:PATH=${prefix}/lib/cmake/FAST")
  message(FATAL_ERROR "package test: the example found FAST elsewhere (${fast_dir})")
endif()
step("build" ${CMAKE_COMMAND} --build ${build} ${config_args} --parallel 2)

find_program(demo custom_device_demo PATHS ${build} ${build}/${BUILD_TYPE} NO_DEFAULT_PATH REQUIRED)

# yaml-cpp reaches the link as its imported target (the library file), not as a bare -lyaml-cpp.
file(GLOB_RECURSE link_files ${build}/build.ninja ${build}/*link.txt)
set(link_text "")
foreach(f IN LISTS link_files)
  file(READ ${f} t)
  string(APPEND link_text "${t}")
endforeach()
if(link_text MATCHES "-lyaml-cpp" OR NOT link_text MATCHES "libyaml-cpp")
  message(FATAL_ERROR "package test: the example does not link yaml-cpp through its imported target")
endif()

step("run" ${demo})
message("${step_output}")

# A malformed scenario: an unknown key in the sun sensor's entry of the vehicle file. The expected
# error names it at its line and column, then the scenario's reference to the vehicle file.
function(position_of text needle out)  # "LINE:COL" (1-based) of the first occurrence, or fails
  string(FIND "${text}" "${needle}" at)
  if(at LESS 0)
    message(FATAL_ERROR "package test: no '${needle}' in the example's files")
  endif()
  string(SUBSTRING "${text}" 0 ${at} before)
  string(REGEX MATCHALL "\n" newlines "${before}")
  list(LENGTH newlines line)
  math(EXPR line "${line} + 1")
  string(FIND "${before}" "\n" line_start REVERSE)
  math(EXPR column "${at} - ${line_start}")
  set(${out} "${line}:${column}" PARENT_SCOPE)
endfunction()
set(broken ${WORK_DIR}/broken)
file(MAKE_DIRECTORY ${broken})
file(READ ${EXAMPLE_DIR}/scenario.yaml scenario)
file(WRITE ${broken}/scenario.yaml "${scenario}")
file(READ ${EXAMPLE_DIR}/vehicle.yaml vehicle)
string(FIND "${vehicle}" "noise_deg:" first)
string(FIND "${vehicle}" "noise_deg:" last REVERSE)
if(NOT first EQUAL last)
  message(FATAL_ERROR "package test: expected one 'noise_deg:' (the sun sensor's) in ${EXAMPLE_DIR}/vehicle.yaml")
endif()
string(REPLACE "noise_deg:" "noise_dg:" vehicle "${vehicle}")
file(WRITE ${broken}/vehicle.yaml "${vehicle}")
position_of("${vehicle}" "noise_dg:" key_at)
position_of("${scenario}" "vehicle.yaml" ref_at)  # spacecraft[0].vehicle
set(expected "${broken}/vehicle.yaml:${key_at}: key 'devices[0].noise_dg': unknown key (did you mean 'noise_deg'?)
${broken}/scenario.yaml:${ref_at}: key 'spacecraft[0].vehicle': vehicle file '${broken}/vehicle.yaml' has errors")
execute_process(COMMAND ${demo} ${broken}/scenario.yaml RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
string(STRIP "${err}" err)
if(rc EQUAL 0 OR NOT err STREQUAL expected)
  message("stdout:\n${out}\nstderr:\n${err}")
  message(FATAL_ERROR "package test: the malformed scenario gave exit ${rc} and the error above; expected a "
                      "non-zero exit and exactly\n${expected}")
endif()
message(STATUS "package test: malformed scenario refused (exit ${rc}):\n${err}")

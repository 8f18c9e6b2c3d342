# Run by the CTest test package_custom_device (tests/package/CMakeLists.txt) as cmake -P, with
# FAST_BUILD_DIR, WORK_DIR, EXAMPLE_DIR, GENERATOR, MAKE_PROGRAM, CXX_COMPILER and BUILD_TYPE.
# Every step must succeed; the first that fails fails the test with its output. The steps: install,
# check what was installed, configure the example out of tree, build it, run it (its own checks must
# pass).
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
file(GLOB_RECURSE private_files RELATIVE ${prefix} ${prefix}/include/*internal.h ${prefix}/include/*test*)
list(APPEND private_files include/fast/dynamics/test_models.h include/fast/core/testing/alloc_counter.h)
foreach(f IN LISTS private_files)
  if(EXISTS ${prefix}/${f})
    message(FATAL_ERROR "package test: the install has a test or internal file ${f}")
  endif()
endforeach()
file(READ ${prefix}/lib/cmake/FAST/FASTTargets.cmake targets)
if(targets MATCHES "fast_warnings|${FAST_BUILD_DIR}")
  message(FATAL_ERROR "package test: FASTTargets.cmake refers to the build tree or fast_warnings")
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
step("run" ${demo})
message("${step_output}")

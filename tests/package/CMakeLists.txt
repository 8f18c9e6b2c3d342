# The installed package works for a user: `cmake --install` into a prefix in the build tree, then
# examples/custom-device configured out of tree against it (same generator, compiler and build type),
# built with warnings as errors, and run (it checks its own figures). Labels: package, slow.
if(NOT FAST_INSTALL)
  fast_optional_missing("package_custom_device" "FAST_INSTALL is OFF")
  return()
endif()
add_test(NAME package_custom_device
         COMMAND ${CMAKE_COMMAND}
                 -DFAST_BUILD_DIR=${PROJECT_BINARY_DIR}
                 -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/work
                 -DEXAMPLE_DIR=${PROJECT_SOURCE_DIR}/examples/custom-device
                 -DGENERATOR=${CMAKE_GENERATOR}
                 -DMAKE_PROGRAM=${CMAKE_MAKE_PROGRAM}
                 -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
                 -DBUILD_TYPE=$<CONFIG>
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/package_test.cmake)
fast_test_properties(package_custom_device SLOW LABELS package TIMEOUT 300)

# fast_layer(NAME SOURCES ... DEPS ...): one library per layer; a layer links only the layers before it.
function(fast_layer name)
  cmake_parse_arguments(L "" "" "SOURCES;DEPS" ${ARGN})
  add_library(fast_${name} ${L_SOURCES})
  add_library(FAST::${name} ALIAS fast_${name})
  target_include_directories(fast_${name} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>
                                                 $<INSTALL_INTERFACE:include>)
  target_link_libraries(fast_${name} PUBLIC ${L_DEPS} PRIVATE fast_warnings)
endfunction()

# fast_test(NAME SOURCES ... DEPS ...): a GoogleTest executable registered with CTest.
function(fast_test name)
  cmake_parse_arguments(T "" "" "SOURCES;DEPS;LABELS" ${ARGN})
  if(NOT FAST_BUILD_TESTS)
    return()
  endif()
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_DEPS} GTest::gtest GTest::gtest_main fast_warnings)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "${T_LABELS}")
endfunction()

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

option(FAST_INSTALL "Install the layer libraries and headers as a CMake package (find_package(FAST))" ON)

# fast_layer(NAME SOURCES ... DEPS ... [NO_INSTALL]): one library per layer; a layer links only the
# layers before it. Every layer is part of the installed package (FAST::NAME, headers under
# include/fast/NAME) unless NO_INSTALL; fast_install_package() decides at the end of the configure
# whether each one can be exported (see there).
function(fast_layer name)
  cmake_parse_arguments(L "NO_INSTALL" "" "SOURCES;DEPS" ${ARGN})
  add_library(fast_${name} ${L_SOURCES})
  add_library(FAST::${name} ALIAS fast_${name})
  set_target_properties(fast_${name} PROPERTIES EXPORT_NAME ${name})
  target_include_directories(fast_${name} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>
                                                 $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  # Consumers of the installed package need C++20; inside the build CMAKE_CXX_STANDARD sets it, and
  # the Simbody mirror (tests/simbody) must stay free to compile as C++17.
  target_compile_features(fast_${name} PRIVATE cxx_std_20 INTERFACE $<INSTALL_INTERFACE:cxx_std_20>)
  # The warning set is for our own sources: BUILD_INTERFACE keeps it out of the installed package.
  target_link_libraries(fast_${name} PUBLIC ${L_DEPS} PRIVATE $<BUILD_INTERFACE:fast_warnings>)
  if(NOT L_NO_INSTALL)
    set_property(GLOBAL APPEND PROPERTY FAST_PACKAGE_LAYERS ${name})
    set_property(TARGET fast_${name} PROPERTY FAST_HEADER_DIR ${CMAKE_CURRENT_SOURCE_DIR})
  else()
    # Its headers (X.h of each source X.cc) stay out of an installed layer of the same directory.
    foreach(src IN LISTS L_SOURCES)
      get_filename_component(stem ${src} NAME_WE)
      set_property(GLOBAL APPEND PROPERTY FAST_UNINSTALLED_HEADERS ${CMAKE_CURRENT_SOURCE_DIR}/${stem}.h)
    endforeach()
  endif()
endfunction()

# Tests. Every test carries a TIMEOUT and exactly one of the labels `fast` or `slow`, and may carry
# `concurrent` (docs/testing.md):
#   fast        quick tests of the code: the dev stage and the ASan+UBSan stage run them
#   slow        whole-scenario runs, the browser, the package, the fuzzer: the dev stage only
#   concurrent  threads, processes and shared memory (hydra, rmem, spacecraft, view): the TSan stage
# scripts/test builds, for a sanitizer stage, only the targets its tests need: the custom targets
# tests-fast and tests-concurrent (fast_test_stage_targets(), at the end of the configure).
set(FAST_TEST_TIMEOUT 60 CACHE STRING "Timeout in seconds of a test that names none")
set(FAST_TEST_TIMEOUT_SCALE 1 CACHE STRING "Factor on every test timeout (the sanitizer presets raise it)")

# A missing optional tool is a configure error when FAST_REQUIRE_ALL is on (CI), not a test that is
# silently not registered. fast_optional_missing(PART WHY...): PART cannot be built because of WHY
# (the strings joined), which names the package to install; under FAST_REQUIRE_ALL a fatal error,
# else a status line.
function(fast_optional_missing part)
  string(JOIN "" why ${ARGN})
  if(FAST_REQUIRE_ALL)
    message(FATAL_ERROR "${part}: ${why}.\nFAST_REQUIRE_ALL is ON (default: the environment's CI, now "
                        "'$ENV{CI}'): every part must be built and its tests registered. Install what is "
                        "missing (scripts/setup), or configure with -DFAST_REQUIRE_ALL=OFF outside CI.")
  endif()
  message(STATUS "${part}: skipped, ${why}")
endfunction()

# _fast_test_labels(OUT SLOW LABELS...): LABELS with `slow` or `fast` added.
function(_fast_test_labels out slow)
  set(labels ${ARGN})
  list(REMOVE_ITEM labels fast slow)
  if(slow)
    list(APPEND labels slow)
  else()
    list(APPEND labels fast)
  endif()
  set(${out} ${labels} PARENT_SCOPE)
endfunction()

# _fast_test_timeout(OUT SECONDS): SECONDS (FAST_TEST_TIMEOUT when empty) times FAST_TEST_TIMEOUT_SCALE.
function(_fast_test_timeout out seconds)
  if(NOT seconds)
    set(seconds ${FAST_TEST_TIMEOUT})
  endif()
  math(EXPR t "${seconds} * ${FAST_TEST_TIMEOUT_SCALE}")
  set(${out} ${t} PARENT_SCOPE)
endfunction()

# Records TARGETS as needed by the stages of LABELS (tests-fast, tests-concurrent).
function(_fast_test_stage_record labels)
  foreach(stage fast concurrent)
    if(stage IN_LIST labels)
      set_property(GLOBAL APPEND PROPERTY FAST_STAGE_TARGETS_${stage} ${ARGN})
    endif()
  endforeach()
endfunction()

# fast_test(NAME SOURCES ... DEPS ... [LABELS ...] [SLOW] [SERIAL] [SLOW_CASES REGEX] [TIMEOUT SECONDS]): a
# GoogleTest executable whose tests are registered with CTest one by one, labelled `fast` (or
# `slow` with SLOW; the tests whose name matches REGEX `slow` too), with a timeout of SECONDS
# (default FAST_TEST_TIMEOUT) each, run alone with SERIAL. Its main is fast_gtest_main (tests/support/gtest_main.cc), which
# also puts tests/support, the test helpers, on its include path.
function(fast_test name)
  cmake_parse_arguments(T "SLOW;SERIAL" "TIMEOUT;SLOW_CASES" "SOURCES;DEPS;LABELS" ${ARGN})
  if(NOT FAST_BUILD_TESTS)
    return()
  endif()
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_DEPS} fast_gtest_main fast_warnings)
  _fast_test_labels(labels "${T_SLOW}" ${T_LABELS})
  _fast_test_timeout(timeout "${T_TIMEOUT}")
  # fast_gtest_main fails a test whose fixture failed (GoogleTest would print "[  SKIPPED ]" for
  # it, which gtest_discover_tests' SKIP_REGULAR_EXPRESSION takes as a skip) and exits 77 when
  # every selected test skipped.
  # SERIAL: the cases run alone (real time, which other tests on the same cores would disturb).
  set(serial "")
  if(T_SERIAL)
    set(serial RUN_SERIAL TRUE)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_LIST ${name}_TESTS
                       PROPERTIES TIMEOUT ${timeout} SKIP_RETURN_CODE 77 ${serial})
  if(T_SLOW_CASES)
    _fast_test_labels(slow_labels TRUE ${T_LABELS})
    fast_gtest_labels(${name} "${labels}" "${T_SLOW_CASES}" "${slow_labels}")
  else()
    fast_gtest_labels(${name} "${labels}")
  endif()
  _fast_test_stage_record("${labels}" ${name})
endfunction()

# fast_gtest_labels(TARGET LABELS [REGEX OTHER_LABELS]): LABELS (a list) on every test
# gtest_discover_tests(TARGET TEST_LIST TARGET_TESTS) finds, OTHER_LABELS on those whose name
# matches REGEX; set when ctest reads the directory. gtest_discover_tests' PROPERTIES cannot carry
# a list: its ';' is lost on the way and each label becomes a property name.
function(fast_gtest_labels target labels)
  set(f ${CMAKE_CURRENT_BINARY_DIR}/${target}_labels.cmake)
  if(ARGC GREATER 3)
    string(REPLACE "\\" "\\\\" regex "${ARGV2}")  # a quoted argument in the file
    file(WRITE ${f} "foreach(t IN LISTS ${target}_TESTS)
  if(t MATCHES \"${regex}\")
    set_tests_properties(\${t} PROPERTIES LABELS \"${ARGV3}\")
  else()
    set_tests_properties(\${t} PROPERTIES LABELS \"${labels}\")
  endif()
endforeach()
")
  else()
    file(WRITE ${f} "if(${target}_TESTS)\n  set_tests_properties(\${${target}_TESTS} PROPERTIES LABELS \"${labels}\")\nendif()\n")
  endif()
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${f})
endfunction()

# fast_test_properties(TEST... [SLOW] [TIMEOUT SECONDS] [LABELS ...] [TARGETS ...] [PROPERTIES ...]):
# for tests made with add_test: the labels and the timeout as fast_test gives them, and PROPERTIES
# (name value pairs, values without ';': set list values with set_tests_properties); TARGETS are
# the build targets the tests run (for the sanitizer stages' builds).
function(fast_test_properties)
  cmake_parse_arguments(T "SLOW" "TIMEOUT" "LABELS;TARGETS;PROPERTIES" ${ARGN})
  _fast_test_labels(labels "${T_SLOW}" ${T_LABELS})
  _fast_test_timeout(timeout "${T_TIMEOUT}")
  set_tests_properties(${T_UNPARSED_ARGUMENTS} PROPERTIES LABELS "${labels}" TIMEOUT ${timeout} ${T_PROPERTIES})
  _fast_test_stage_record("${labels}" ${T_TARGETS})
endfunction()

# The custom targets tests-fast and tests-concurrent: every target the tests of that label run.
# Called once, at the end of the top-level CMakeLists.txt.
function(fast_test_stage_targets)
  if(NOT FAST_BUILD_TESTS)
    return()
  endif()
  foreach(stage fast concurrent)
    get_property(targets GLOBAL PROPERTY FAST_STAGE_TARGETS_${stage})
    list(REMOVE_DUPLICATES targets)
    add_custom_target(tests-${stage})
    if(targets)
      add_dependencies(tests-${stage} ${targets})
    endif()
  endforeach()
endfunction()

# Packages FASTConfig.cmake can find for its users (keep in step with cmake/FASTConfig.cmake.in): a
# layer may link imported targets named <package>::... or <package> (yaml-cpp 0.7 names its target
# `yaml-cpp`). A layer that links an imported target of any other package, or one of our targets
# that is not an installed layer, is left out of the package with a message, so the export never
# refers to what it lacks. The config finds only the packages the installed layers link.
set(FAST_PACKAGE_DEPENDENCIES Eigen3 SUNDIALS fmt Threads yaml-cpp)

# The imported targets visible in a directory: its own and those of the directories above it (a
# find_package in a layer's directory makes targets the top level, where the package is decided,
# cannot see).
function(_fast_visible_imported_targets dir out)
  set(all "")
  while(dir)
    get_property(here DIRECTORY ${dir} PROPERTY IMPORTED_TARGETS)
    list(APPEND all ${here})
    get_property(dir DIRECTORY ${dir} PROPERTY PARENT_DIRECTORY)
  endwhile()
  set(${out} ${all} PARENT_SCOPE)
endfunction()

# Installs every installable layer into the export set FASTTargets with FASTConfig.cmake and
# FASTConfigVersion.cmake under lib/cmake/FAST. Called once, after every layer is defined.
function(fast_install_package)
  if(NOT FAST_INSTALL)
    return()
  endif()
  get_property(layers GLOBAL PROPERTY FAST_PACKAGE_LAYERS)
  get_property(uninstalled_headers GLOBAL PROPERTY FAST_UNINSTALLED_HEADERS)
  list(JOIN FAST_PACKAGE_DEPENDENCIES "|" known)
  set(installed "")
  set(skipped "")
  set(sundials_components "")
  set(packages "")
  set(package_targets "")
  foreach(layer IN LISTS layers)  # defined in dependency order
    get_target_property(libs fast_${layer} LINK_LIBRARIES)
    get_target_property(ilibs fast_${layer} INTERFACE_LINK_LIBRARIES)
    get_target_property(src fast_${layer} SOURCE_DIR)
    _fast_visible_imported_targets(${src} visible)
    set(why "")
    set(components "")
    set(layer_packages "")
    set(layer_targets "")
    foreach(lib IN LISTS libs ilibs)
      if(lib MATCHES "^\\$<" OR lib MATCHES "^::@" OR lib MATCHES "-NOTFOUND$")
        continue()  # generator expressions (the warning set, PRIVATE items of the export), markers
      endif()
      if(lib IN_LIST visible)
        set(imported TRUE)
        set(aliased FALSE)
      elseif(TARGET ${lib})
        get_target_property(imported ${lib} IMPORTED)
        get_target_property(aliased ${lib} ALIASED_TARGET)
      else()
        continue()  # plain flags and library names
      endif()
      if(imported)
        if(NOT lib MATCHES "^(${known})(::|$)")
          set(why "links ${lib}, from a package FASTConfig.cmake does not find")
          break()
        endif()
        list(APPEND layer_packages ${CMAKE_MATCH_1})
        list(APPEND layer_targets ${lib})
        if(lib MATCHES "^SUNDIALS::(.+)$")
          list(APPEND components ${CMAKE_MATCH_1})
        endif()
      else()
        if(aliased)
          set(lib ${aliased})
        endif()
        if(NOT lib MATCHES "^fast_(.+)$" OR NOT CMAKE_MATCH_1 IN_LIST installed)
          set(why "links ${lib}, which is not an installed layer")
          break()
        endif()
      endif()
    endforeach()
    if(why)
      list(APPEND skipped "${layer} (${why})")
      continue()
    endif()
    list(APPEND installed ${layer})
    list(APPEND sundials_components ${components})
    list(APPEND packages ${layer_packages})
    list(APPEND package_targets ${layer_targets})
    if(FAST_SANITIZE)  # the libraries are instrumented: their users must link the runtime
      string(REPLACE ";" "," san "${FAST_SANITIZE}")
      target_link_options(fast_${layer} INTERFACE $<INSTALL_INTERFACE:-fsanitize=${san}>)
    endif()
    install(TARGETS fast_${layer} EXPORT FASTTargets
            ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
            LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
            RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
    get_target_property(dir fast_${layer} FAST_HEADER_DIR)
    # Test helpers, the layers' internal headers (*internal.h) and the headers of NO_INSTALL layers
    # in the same directory stay out.
    set(excluded "")
    foreach(h IN LISTS uninstalled_headers)
      get_filename_component(hdir ${h} DIRECTORY)
      if(hdir STREQUAL dir)
        get_filename_component(hname ${h} NAME)
        list(APPEND excluded PATTERN ${hname} EXCLUDE)
      endif()
    endforeach()
    install(DIRECTORY ${dir}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/fast/${layer}
            FILES_MATCHING PATTERN "*.h"
            PATTERN "*_test.h" EXCLUDE PATTERN "test_*.h" EXCLUDE PATTERN "*internal.h" EXCLUDE
            PATTERN "testing" EXCLUDE PATTERN "testdata" EXCLUDE ${excluded})
  endforeach()
  if(NOT installed)
    return()
  endif()
  list(REMOVE_DUPLICATES sundials_components)
  list(JOIN sundials_components " " FAST_SUNDIALS_COMPONENTS)
  list(REMOVE_DUPLICATES packages)
  list(REMOVE_DUPLICATES package_targets)
  set(FAST_PACKAGES ${packages})
  set(FAST_PACKAGE_TARGETS ${package_targets})
  set(FAST_INSTALLED_LAYERS ${installed})
  set(cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/FAST)
  install(EXPORT FASTTargets NAMESPACE FAST:: DESTINATION ${cmake_dir})
  configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/FASTConfig.cmake.in
                                ${PROJECT_BINARY_DIR}/package/FASTConfig.cmake INSTALL_DESTINATION ${cmake_dir})
  # Before 1.0 a minor version may break the API.
  write_basic_package_version_file(${PROJECT_BINARY_DIR}/package/FASTConfigVersion.cmake
                                   VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
  install(FILES ${PROJECT_BINARY_DIR}/package/FASTConfig.cmake
                ${PROJECT_BINARY_DIR}/package/FASTConfigVersion.cmake DESTINATION ${cmake_dir})
  list(TRANSFORM installed PREPEND "FAST::" OUTPUT_VARIABLE shown)
  list(JOIN shown " " shown)
  message(STATUS "FAST package: installs ${shown}")
  foreach(s IN LISTS skipped)
    message(STATUS "FAST package: leaves out layer ${s}")
  endforeach()
endfunction()

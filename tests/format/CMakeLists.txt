# The formatting check (check_format.cmake): every tracked C and C++ source is as clang-format
# writes it (.clang-format at the top). The second test runs it on fixture/, a misformatted file
# and a formatted one, and expects exactly the first named. A missing clang-format is a configure
# error under FAST_REQUIRE_ALL (CI), else the tests are not registered.
find_program(FAST_CLANG_FORMAT NAMES clang-format-14 clang-format DOC "clang-format (package clang-format)")
if(NOT FAST_CLANG_FORMAT)
  fast_optional_missing("format_clang_format" "no clang-format (package clang-format, scripts/packages.d/core.list)")
  return()
endif()
add_test(NAME format_clang_format
         COMMAND ${CMAKE_COMMAND} -DCLANG_FORMAT=${FAST_CLANG_FORMAT} -DROOT=${PROJECT_SOURCE_DIR}
                 "-DEXCLUDE=^tests/(layering|format)/fixture/"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_format.cmake)
add_test(NAME format_check_catches_a_misformatted_file
         COMMAND ${CMAKE_COMMAND} -DCLANG_FORMAT=${FAST_CLANG_FORMAT} -DROOT=${PROJECT_SOURCE_DIR}
                 -DFILES=tests/format/fixture/misformatted.cc,tests/format/fixture/formatted.cc
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_format.cmake)
set_tests_properties(format_check_catches_a_misformatted_file PROPERTIES
                     PASS_REGULAR_EXPRESSION
                     "format: 1 of 2 files \\(from the files given\\) are not as [^\n]*\n  tests/format/fixture/misformatted.cc\n")
fast_test_properties(format_clang_format format_check_catches_a_misformatted_file LABELS format TIMEOUT 120)

# Broken scenario files: `fast run` on each file of broken/ must exit non-zero before the
# run starts, with the message the file's `# expect:` line gives (check_broken.cmake checks all of
# them, and that there are at least 30). checker_fixture/ holds a file whose expected message is
# wrong and one that runs: the checker must fail on them, so it is known to be able to. Labels:
# scenario, fast (the ASan+UBSan stage runs the reader's error paths this way).
add_test(NAME scenario_broken_files
         COMMAND ${CMAKE_COMMAND} -DFAST=$<TARGET_FILE:fast> -DDIR=${CMAKE_CURRENT_SOURCE_DIR}/broken
                 -DOUT=${CMAKE_CURRENT_BINARY_DIR}/broken-out -P ${CMAKE_CURRENT_SOURCE_DIR}/check_broken.cmake)
fast_test_properties(scenario_broken_files LABELS scenario TIMEOUT 120 TARGETS fast)

add_test(NAME scenario_broken_checker_fails
         COMMAND ${CMAKE_COMMAND} -DFAST=$<TARGET_FILE:fast> -DDIR=${CMAKE_CURRENT_SOURCE_DIR}/checker_fixture
                 -DOUT=${CMAKE_CURRENT_BINARY_DIR}/checker-fixture-out
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_broken.cmake)
# Passes only on the checker's reports of all three faults (its own exit status is not used).
fast_test_properties(scenario_broken_checker_fails LABELS scenario TIMEOUT 120 TARGETS fast)
set_tests_properties(
  scenario_broken_checker_fails
  PROPERTIES PASS_REGULAR_EXPRESSION
             "2 of 2 broken scenario files do not match:.*starts_run\\.yaml:.*exit status 0 \\(expected non-zero\\).*the run started: [^\n]*summary\\.json.*wrong_expectation\\.yaml:.*standard error does not begin with the expected line.*expected:[^\n]*\n[^\n]*:8:10: key 'timing\\.mode'.*got:[^\n]*\n[^\n]*:8:9: key 'timing\\.mode'.*2 broken scenario files in.*expected at least 30")

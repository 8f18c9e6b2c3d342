# The layering check (check_layering.cmake): each library under src/fast includes only the layers
# it links (fast_layer DEPS, transitively) and no test helper lives in a library folder. The second
# test runs it on fixture/, a tree with a wrong include and a test helper, and expects both named.
#
# Known and reported, to be moved to tests/support (fast_test puts that folder on every test's include
# path; the installed package already leaves them out by name: test_*, testing/).
set(_fast_layering_known)
list(JOIN _fast_layering_known "," _fast_layering_known)  # one argument; the script splits it
add_test(NAME layering_libraries_include_only_what_they_link
         COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR}/src/fast "-DKNOWN=${_fast_layering_known}"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_layering.cmake)
add_test(NAME layering_check_catches_a_wrong_include
         COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_CURRENT_SOURCE_DIR}/fixture/src/fast
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_layering.cmake)
set_tests_properties(layering_check_catches_a_wrong_include PROPERTIES
                     PASS_REGULAR_EXPRESSION
                     "devices/device.cc:3: layer 'devices' includes 'fast/hydra/packet.h': it does not link layer 'hydra'.*devices/rig_helper.h: includes GoogleTest")
fast_test_properties(layering_libraries_include_only_what_they_link layering_check_catches_a_wrong_include
                     LABELS layering TIMEOUT 60)

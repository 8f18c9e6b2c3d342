# Distributed real time through `fast run --mode realtime --processes` (fct.yaml with flight software
# as processes, 150 s of the wall clock; a spacecraft process killed in a 12 s run), and the live
# view of real-time runs (view_test.cc). RUN_SERIAL: real
# time on two cores must not share them with other tests. Measured alone on this 2-core VM: the
# whole test 170 s.
fast_test(realtime_processes_test SOURCES realtime_test.cc view_test.cc LABELS "realtime;integration" SLOW SERIAL TIMEOUT 600)
if(TARGET realtime_processes_test)
  target_compile_definitions(realtime_processes_test PRIVATE FAST_SCENARIOS="${PROJECT_SOURCE_DIR}/scenarios"
                                                             FAST_EXECUTABLE="$<TARGET_FILE:fast>")
  find_package(Boost 1.74 REQUIRED)  # Beast's WebSocket client (the live view's tests)
  target_link_libraries(realtime_processes_test PRIVATE yaml-cpp Boost::headers)
  add_dependencies(realtime_processes_test fast)
endif()
# Ctrl-C of an embedded real-time run leaves the run directory of the run so far (tests/rundir's
# two-robot scenario; about 5 s).
fast_test(realtime_interrupt_test SOURCES interrupt_test.cc LABELS "realtime;integration" SERIAL TIMEOUT 120)
if(TARGET realtime_interrupt_test)
  target_compile_definitions(realtime_interrupt_test PRIVATE RUNDIR_TESTDATA="${PROJECT_SOURCE_DIR}/tests/rundir"
                                                             FAST_EXECUTABLE="$<TARGET_FILE:fast>")
  add_dependencies(realtime_interrupt_test fast)
endif()

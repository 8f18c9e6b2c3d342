# Distributed real time through `fast run --mode realtime --processes` (fct.yaml with flight software
# as processes, 150 s of the wall clock; a spacecraft process killed in a 12 s run). RUN_SERIAL: real
# time on two cores must not share them with other tests. Measured alone on this 2-core VM: the
# whole test 170 s.
fast_test(realtime_processes_test SOURCES realtime_test.cc LABELS "realtime;integration" SLOW SERIAL TIMEOUT 600)
if(TARGET realtime_processes_test)
  target_compile_definitions(realtime_processes_test PRIVATE FAST_SCENARIOS="${PROJECT_SOURCE_DIR}/scenarios"
                                                             FAST_EXECUTABLE="$<TARGET_FILE:fast>")
  target_link_libraries(realtime_processes_test PRIVATE yaml-cpp)
  add_dependencies(realtime_processes_test fast)
endif()

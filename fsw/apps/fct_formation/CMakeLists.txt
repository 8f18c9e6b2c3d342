# FCT formation flight software: fct_formation, run by `fast run` for scenarios whose
# spacecraft name `fsw: {program: fct_formation}` (scenarios/fct.yaml, scenarios/fct-degraded.yaml).
fsw_app(fct_formation SOURCES fct_formation.c fct_plan.c fct_clock.c INTERFACES fct_robot)
# fsw_app.h sits one folder up (fsw/apps); fct_formation.h here (the tests include it too).
foreach(_t fsw_app_fct_formation fct_formation)
  target_include_directories(${_t} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
endforeach()
target_include_directories(fsw_app_fct_formation PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(fsw_app_fct_formation PRIVATE m)
target_link_libraries(fct_formation PRIVATE m)

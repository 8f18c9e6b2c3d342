# Flight software on the flight processor through `fast run`: scenarios whose spacecraft
# say `fsw: {arch: ppc}`, their FSW the PowerPC build of fsw/ under qemu-ppc. Label ppc; each test
# skips only when this build has no PowerPC flight software (no cross compiler) or no qemu-ppc,
# which is a configure error under FAST_REQUIRE_ALL (CI).
#   ppc_scenario_test   rate damping (bit-identical to native), the FCT formation with the leader
#                       on PowerPC (fct_one_ppc.yaml), a killed PowerPC FSW process (fsw_lost),
#                       scenarios/fct.yaml with every robot on PowerPC against native (digest)
#   ppc_realtime_test   fct-ppc.yaml in distributed real time (label realtime, run alone)
if(FAST_FSW_PPC)
  set(_ppc_built 1)
else()
  set(_ppc_built 0)
endif()
fast_test(ppc_scenario_test SOURCES ppc_scenario_test.cc DEPS FAST::run LABELS "ppc;integration" SLOW TIMEOUT 120)
if(TARGET ppc_scenario_test)
  if(FAST_FSW_PPC)
    add_dependencies(ppc_scenario_test fsw_ppc)
  endif()
  target_compile_definitions(ppc_scenario_test PRIVATE
                             PPC_TESTDATA="${CMAKE_CURRENT_SOURCE_DIR}" FAST_SCENARIOS="${PROJECT_SOURCE_DIR}/scenarios"
                             FAST_RUN_TESTDATA="${PROJECT_SOURCE_DIR}/src/fast/run/testdata"
                             FAST_FSW_PPC_BUILT=${_ppc_built})
endif()
# The same flight software in distributed real time (fct-ppc.yaml, 20 s of the wall clock, a process
# per spacecraft): label realtime, run alone.
fast_test(ppc_realtime_test SOURCES ppc_realtime_test.cc DEPS FAST::run LABELS "realtime;ppc;integration" SLOW SERIAL TIMEOUT 120)
if(TARGET ppc_realtime_test)
  if(FAST_FSW_PPC)
    add_dependencies(ppc_realtime_test fsw_ppc)
  endif()
  target_compile_definitions(ppc_realtime_test PRIVATE FAST_SCENARIOS="${PROJECT_SOURCE_DIR}/scenarios"
                                                       FAST_EXECUTABLE="$<TARGET_FILE:fast>" FAST_FSW_PPC_BUILT=${_ppc_built})
  target_link_libraries(ppc_realtime_test PRIVATE yaml-cpp)
  add_dependencies(ppc_realtime_test fast)
endif()

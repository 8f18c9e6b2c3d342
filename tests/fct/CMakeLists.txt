# The FCT formation flight software (fsw/apps/fct_formation) and its scenarios (the clock-offset
# test, the FCT scenarios). Label: fct; the scenario runs are slow (dev stage only; up to 12 s
# a case on 2 cores, hence 120 s).
#   fct_fsw_test       the clock-offset estimator, the formation reference and the command line,
#                      without a simulator (synthetic round trips, delay bursts included)
#   fct_scenario_test  scenarios/fct.yaml, scenarios/fct-degraded.yaml and clock_offset.yaml
#                      through fast::run::Run, against the figures of summary.json
fast_test(fct_fsw_test SOURCES fct_fsw_test.cc DEPS fsw_app_fct_formation LABELS fct)
fast_test(fct_scenario_test SOURCES fct_scenario_test.cc DEPS FAST::run LABELS "fct;integration" SLOW TIMEOUT 120)
if(TARGET fct_scenario_test)
  target_compile_definitions(fct_scenario_test PRIVATE FCT_SCENARIOS="${PROJECT_SOURCE_DIR}/scenarios"
                                                       FCT_TESTDATA="${CMAKE_CURRENT_SOURCE_DIR}")
endif()
# fct_digest_test: `fast run scenarios/fct.yaml` embedded, on two threads, with --processes, and
# with another seed (the digests); radio.yaml (links with a data rate) the same three ways.
fast_test(fct_digest_test SOURCES fct_digest_test.cc LABELS "fct;xproc;integration" SLOW TIMEOUT 120)
if(TARGET fct_digest_test)
  target_compile_definitions(fct_digest_test PRIVATE FCT_SCENARIOS="${PROJECT_SOURCE_DIR}/scenarios"
                                                     FCT_TESTDATA="${CMAKE_CURRENT_SOURCE_DIR}"
                                                     FAST_EXECUTABLE="$<TARGET_FILE:fast>")
  add_dependencies(fct_digest_test fast)
endif()

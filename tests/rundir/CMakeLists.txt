# Run directories: `fast run` refuses a scenario name that is not a plain name, an --out it cannot
# use (before anything runs) and an existing non-empty run directory (unless --overwrite, which
# cleans a FAST run directory without following links out of it); a full disk leaves no summary.json.
# Label: rundir.
fast_test(rundir_test SOURCES rundir_test.cc LABELS "rundir;integration" TIMEOUT 120)
if(TARGET rundir_test)
  target_compile_definitions(rundir_test PRIVATE FAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                 RUNDIR_TESTDATA="${CMAKE_CURRENT_SOURCE_DIR}"
                                                 FAST_EXECUTABLE="$<TARGET_FILE:fast>")
  add_dependencies(rundir_test fast)
endif()
# rundir_memory_test: fct.yaml for 600 and 7200 simulated seconds through fast::run::Run, each in a
# child process, the peak resident set flat (about a minute on two cores: slow).
fast_test(rundir_memory_test SOURCES memory_test.cc DEPS FAST::run LABELS "rundir;integration" SLOW TIMEOUT 300)
if(TARGET rundir_memory_test)
  target_compile_definitions(rundir_memory_test PRIVATE FAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                        FAST_EXECUTABLE="$<TARGET_FILE:fast>")
endif()

# Checkpoint and resume of whole runs through `fast run --checkpoint-every / --resume`: fct.yaml
# resumed from three checkpoints on one and two threads, with flight software as threads and as
# processes, after SIGKILL; formation5.yaml; a CVODE scenario; every refused checkpoint.
fast_test(checkpoint_test SOURCES checkpoint_test.cc LABELS "checkpoint;integration" SLOW TIMEOUT 900)
if(TARGET checkpoint_test)
  target_compile_definitions(checkpoint_test PRIVATE FAST_SCENARIOS="${PROJECT_SOURCE_DIR}/scenarios"
                                                     CHECKPOINT_TESTDATA="${CMAKE_CURRENT_SOURCE_DIR}"
                                                     FAST_EXECUTABLE="$<TARGET_FILE:fast>")
  add_dependencies(checkpoint_test fast)
endif()

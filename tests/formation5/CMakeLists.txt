# The five-spacecraft TPF-I formation: scenarios/formation5.yaml and its flight software
# fsw/apps/tpf_formation, run by fast::run::Run; with metrology under 1 cm RMS after settling, the
# coarse-only variant (formation5_coarse.yaml) clearly worse; the whole 2400 s with collector clocks at
# +-20 ppm losing no relative sample. About three and a half minutes on two cores.
# Labels: formation5, slow.
fast_test(formation5_test SOURCES formation5_test.cc DEPS FAST::run fsw_app_tpf_formation LABELS formation5 SLOW TIMEOUT 600)
if(TARGET formation5_test)
  target_compile_definitions(formation5_test PRIVATE FAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                     FORMATION5_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
endif()

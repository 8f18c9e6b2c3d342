# Cross-check of FAST's forward dynamics against Simbody 3.7 (an independent engine), and the
# FAST -> Simbody model mirror that bench/dynamics reuses.
find_package(Simbody REQUIRED)

if(NOT TARGET fast_simbody_mirror)
  add_library(fast_simbody_mirror STATIC simbody_mirror.cc)
  target_include_directories(fast_simbody_mirror PUBLIC ${PROJECT_SOURCE_DIR})
  # Simbody stays private: its imported targets make its headers SYSTEM includes of the mirror only.
  target_link_libraries(fast_simbody_mirror PUBLIC FAST::dynamics PRIVATE SimTKsimbody SimTKmath SimTKcommon
                                            fast_warnings)
  # Simbody 3.7's headers fail as C++20 (ambiguous reversed operator==); only this TU sees them.
  set_target_properties(fast_simbody_mirror PROPERTIES CXX_STANDARD 17)
  # Debian's libSimTKcommon is built without NDEBUG and some inline classes (StateImpl's cache
  # entries) change layout with it: with NDEBUG the inline copies crash. Match the library.
  target_compile_options(fast_simbody_mirror PRIVATE -UNDEBUG)
endif()

fast_test(simbody_crosscheck_test SOURCES simbody_crosscheck_test.cc DEPS fast_simbody_mirror FAST::integrate
          LABELS simbody)

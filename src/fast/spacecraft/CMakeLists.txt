find_package(Threads REQUIRED)
fast_layer(spacecraft SOURCES spacecraft.cc formation.cc formation_data.cc relative_board.cc worker_pool.cc pacer.cc
           window_exchange.cc realtime.cc isc_links.cc DEPS FAST::sclk FAST::isc FAST::devices Threads::Threads fmt::fmt)
# Executive.PpsKeeps...: 30 simulated minutes (13 s here, over 3 min under ASan): the dev stage only.
fast_test(spacecraft_test SOURCES spacecraft_test.cc spacecraft_data_test.cc formation_data_test.cc DEPS FAST::spacecraft LABELS concurrent
          SLOW_CASES "^Executive\\.PpsKeeps")
fast_test(formation_test SOURCES formation_test.cc DEPS FAST::spacecraft LABELS concurrent)
fast_test(isc_links_test SOURCES isc_links_test.cc DEPS FAST::spacecraft FAST::scenario LABELS concurrent)
fast_test(worker_pool_test SOURCES worker_pool_test.cc DEPS FAST::spacecraft LABELS concurrent)
fast_test(pacer_test SOURCES pacer_test.cc DEPS FAST::spacecraft LABELS concurrent)

# Split formations over HYDRA (hydra_peers.h). In the build tree only: HYDRA is not in the package.
fast_layer(spacecraft_hydra NO_INSTALL SOURCES hydra_peers.cc DEPS FAST::spacecraft FAST::hydra fmt::fmt)
if(FAST_BUILD_TESTS)
  # Its own main: the binary is also the spacecraft process the tests start (--xproc-child).
  add_executable(spacecraft_xproc_test xproc_test.cc)
  target_link_libraries(spacecraft_xproc_test PRIVATE FAST::spacecraft_hydra FAST::hydra GTest::gtest fast_test_support
                                                      fast_warnings)
  _fast_test_timeout(_timeout 120)
  gtest_discover_tests(spacecraft_xproc_test DISCOVERY_TIMEOUT 60 TEST_LIST spacecraft_xproc_test_TESTS
                       PROPERTIES TIMEOUT ${_timeout})
  fast_gtest_labels(spacecraft_xproc_test "xproc;integration;concurrent;fast")
  _fast_test_stage_record("fast;concurrent" spacecraft_xproc_test)
endif()
fast_layer(spacecraft_rmem NO_INSTALL SOURCES rmem_bridge.cc DEPS FAST::spacecraft FAST::rmem fmt::fmt)

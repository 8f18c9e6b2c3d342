find_package(Threads REQUIRED)
fast_layer(spacecraft SOURCES spacecraft.cc formation.cc realtime.cc DEPS FAST::sclk FAST::devices Threads::Threads fmt::fmt)
fast_test(spacecraft_test SOURCES spacecraft_test.cc DEPS FAST::spacecraft)

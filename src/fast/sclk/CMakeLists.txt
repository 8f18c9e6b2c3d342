fast_layer(sclk SOURCES sclk.cc host_clock.cc DEPS FAST::devices fmt::fmt)
fast_test(sclk_test SOURCES sclk_test.cc DEPS FAST::sclk)
fast_test(sclk_host_clock_test SOURCES host_clock_test.cc DEPS FAST::sclk)

fast_layer(sclk SOURCES sclk.cc DEPS FAST::devices fmt::fmt)
fast_test(sclk_test SOURCES sclk_test.cc DEPS FAST::sclk)

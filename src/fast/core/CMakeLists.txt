fast_layer(core SOURCES error.cc DEPS fmt::fmt)
fast_test(core_test SOURCES error_test.cc time_test.cc DEPS FAST::core)

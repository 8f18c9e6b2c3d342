fast_layer(core SOURCES error.cc archive.cc DEPS fmt::fmt)
fast_test(core_test SOURCES error_test.cc time_test.cc archive_test.cc DEPS FAST::core)

fast_layer(isc SOURCES link.cc DEPS FAST::devices fmt::fmt)
fast_test(isc_test SOURCES isc_test.cc DEPS FAST::isc)

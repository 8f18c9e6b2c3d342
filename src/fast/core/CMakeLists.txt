fast_layer(core SOURCES error.cc archive.cc DEPS fmt::fmt)
fast_test(core_test SOURCES error_test.cc time_test.cc archive_test.cc DEPS FAST::core)

# Allocation counting for the "allocates nothing" tests (replaces the binary's operator new).
add_library(fast_alloc_counter STATIC testing/alloc_counter.cc)
add_library(FAST::alloc_counter ALIAS fast_alloc_counter)
target_include_directories(fast_alloc_counter PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(fast_alloc_counter PRIVATE fast_warnings)

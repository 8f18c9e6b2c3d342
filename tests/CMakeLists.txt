# Cross-layer and integration tests.
add_subdirectory(simbody)

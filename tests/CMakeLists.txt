# Cross-layer and integration tests.
add_subdirectory(simbody)
add_subdirectory(package)

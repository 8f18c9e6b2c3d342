# Run outputs: CSV telemetry (streamed by a writer thread: stream.h), digest (OpenSSL's SHA-256,
# Debian libssl-dev), events, JSON text.
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
find_package(Threads REQUIRED)
fast_layer(telemetry SOURCES telemetry.cc stream.cc DEPS FAST::spacecraft OpenSSL::Crypto fmt::fmt Threads::Threads)
fast_test(telemetry_test SOURCES telemetry_test.cc stream_test.cc DEPS FAST::telemetry)
# HDF5 telemetry (fast run --telemetry-format hdf5; hdf5.h), from Debian's libhdf5-dev (serial);
# without it the library says it was not built. Under FAST_REQUIRE_ALL (CI) it must be there.
find_package(HDF5 COMPONENTS C)
fast_layer(telemetry_hdf5 SOURCES hdf5.cc DEPS FAST::telemetry NO_INSTALL)
if(HDF5_FOUND)
  target_compile_definitions(fast_telemetry_hdf5 PRIVATE FAST_HAVE_HDF5 ${HDF5_C_DEFINITIONS})
  target_include_directories(fast_telemetry_hdf5 SYSTEM PRIVATE ${HDF5_C_INCLUDE_DIRS} ${HDF5_INCLUDE_DIRS})
  target_link_libraries(fast_telemetry_hdf5 PRIVATE ${HDF5_C_LIBRARIES})
else()
  fast_optional_missing("HDF5 telemetry" "libhdf5 not found (Debian package libhdf5-dev)")
endif()

# Run outputs: CSV telemetry (streamed by a writer thread: stream.h), digest (OpenSSL's SHA-256,
# Debian libssl-dev), events, JSON text.
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
find_package(Threads REQUIRED)
fast_layer(telemetry SOURCES telemetry.cc stream.cc DEPS FAST::spacecraft OpenSSL::Crypto fmt::fmt Threads::Threads)
fast_test(telemetry_test SOURCES telemetry_test.cc stream_test.cc DEPS FAST::telemetry)

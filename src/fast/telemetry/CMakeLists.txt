# Run outputs: CSV telemetry, digest (OpenSSL's SHA-256, Debian libssl-dev), events, JSON text.
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
fast_layer(telemetry SOURCES telemetry.cc DEPS FAST::spacecraft OpenSSL::Crypto fmt::fmt)
fast_test(telemetry_test SOURCES telemetry_test.cc DEPS FAST::telemetry)

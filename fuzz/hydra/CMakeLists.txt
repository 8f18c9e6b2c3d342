# libFuzzer targets for the HYDRA packet decoder and for the server's whole message handling
# (ServerCore), built with clang whatever the project compiler is, and a bounded CI run of each
# (ctest -R 'hydra_(packet|server)_fuzz', 15 s and 20 s; labels hydra, fuzz, slow: each is a
# sanitizer build of its own, so only the dev stage runs them).
find_program(FAST_CLANGXX NAMES clang++ clang++-14)
if(NOT FAST_CLANGXX)
  fast_optional_missing("HYDRA decoder fuzzer" "clang++ not found (packages clang and libclang-rt-dev, "
                        "scripts/packages.d/hydra.list)")
  return()
endif()
set(_hydra_src ${PROJECT_SOURCE_DIR}/src/fast/hydra)
set(_fuzz_sources ${CMAKE_CURRENT_SOURCE_DIR}/packet_fuzz.cc ${_hydra_src}/packet.cc ${_hydra_src}/crc32c.cc
                  ${_hydra_src}/control.cc ${PROJECT_SOURCE_DIR}/src/fast/core/error.cc)
file(GLOB _fuzz_headers ${_hydra_src}/*.h ${PROJECT_SOURCE_DIR}/src/fast/core/*.h)
set(_fuzz_bin ${CMAKE_CURRENT_BINARY_DIR}/hydra_packet_fuzzer)
add_custom_command(
  OUTPUT ${_fuzz_bin}
  COMMAND ${FAST_CLANGXX} -std=c++20 -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all
          -Wall -Wextra -Werror -I${PROJECT_SOURCE_DIR}/src ${_fuzz_sources} -lfmt -o ${_fuzz_bin}
  DEPENDS ${_fuzz_sources} ${_fuzz_headers}
  COMMENT "Building the HYDRA packet decoder fuzzer with clang (libFuzzer + ASan + UBSan)"
  VERBATIM)
add_custom_target(hydra_packet_fuzz ALL DEPENDS ${_fuzz_bin})

set(_server_fuzz_sources ${CMAKE_CURRENT_SOURCE_DIR}/server_fuzz.cc ${_hydra_src}/server.cc ${_hydra_src}/net.cc
                         ${_hydra_src}/service.cc ${_hydra_src}/packet.cc ${_hydra_src}/crc32c.cc
                         ${_hydra_src}/control.cc ${PROJECT_SOURCE_DIR}/src/fast/core/error.cc)
set(_server_fuzz_bin ${CMAKE_CURRENT_BINARY_DIR}/hydra_server_fuzzer)
add_custom_command(
  OUTPUT ${_server_fuzz_bin}
  COMMAND ${FAST_CLANGXX} -std=c++20 -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all
          -Wall -Wextra -Werror -I${PROJECT_SOURCE_DIR}/src ${_server_fuzz_sources} -lfmt -pthread
          -o ${_server_fuzz_bin}
  DEPENDS ${_server_fuzz_sources} ${_fuzz_headers}
  COMMENT "Building the HYDRA server fuzzer with clang (libFuzzer + ASan + UBSan)"
  VERBATIM)
add_custom_target(hydra_server_fuzz ALL DEPENDS ${_server_fuzz_bin})
if(FAST_BUILD_TESTS)
  file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/corpus)
  add_test(NAME hydra_packet_fuzz
           COMMAND ${_fuzz_bin} -max_total_time=15 -seed=1 -timeout=5 -rss_limit_mb=1024 -print_final_stats=1
                   ${CMAKE_CURRENT_BINARY_DIR}/corpus ${CMAKE_CURRENT_SOURCE_DIR}/seeds)
  fast_test_properties(hydra_packet_fuzz SLOW LABELS hydra fuzz TIMEOUT 120)
  file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/server_corpus)
  add_test(NAME hydra_server_fuzz
           COMMAND ${_server_fuzz_bin} -max_total_time=20 -seed=1 -timeout=5 -rss_limit_mb=1024 -max_len=4096
                   -print_final_stats=1 ${CMAKE_CURRENT_BINARY_DIR}/server_corpus
                   ${CMAKE_CURRENT_SOURCE_DIR}/server_seeds)
  fast_test_properties(hydra_server_fuzz SLOW LABELS hydra fuzz TIMEOUT 120)
endif()

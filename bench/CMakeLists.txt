# Benchmarks: one program `bench_<name>` per benchmark; scripts/bench NAME builds and runs it.
find_package(benchmark REQUIRED)
file(GLOB _bench_dirs LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(_d IN LISTS _bench_dirs)
  if(IS_DIRECTORY ${_d} AND EXISTS ${_d}/CMakeLists.txt)
    add_subdirectory(${_d})
  endif()
endforeach()

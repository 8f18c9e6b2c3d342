# Layers in dependency order (DESIGN.md section 6); each links only those before it.
add_subdirectory(core)
add_subdirectory(math)
add_subdirectory(dynamics)
add_subdirectory(integrate)
add_subdirectory(devices)
# HYDRA depends on core only (no physics); before spacecraft, whose split formations use it.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/hydra/CMakeLists.txt)
  add_subdirectory(hydra)
endif()
# Layers added as they are built (issue 4 onwards); each guarded so a partial tree configures.
foreach(_layer sclk isc rmem spacecraft scenario telemetry run view)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${_layer}/CMakeLists.txt)
    add_subdirectory(${_layer})
  endif()
endforeach()

# Reflective memory: the simulator's side of the flight-software interface, the
# interface-file reader, the header generator and the host that starts flight software.
find_package(yaml-cpp REQUIRED)
find_package(Threads REQUIRED)

fast_layer(rmem SOURCES layout.cc interface_file.cc memory.cc fsw_host.cc DEPS FAST::core fmt::fmt Threads::Threads)
target_link_libraries(fast_rmem PRIVATE yaml-cpp)

# The generator: interfaces/<name>.yaml -> <name>_rmem.h, the flight software's register header.
add_executable(fast_rmem_gen rmem_gen.cc)
target_link_libraries(fast_rmem_gen PRIVATE FAST::rmem fmt::fmt fast_warnings)

# One generated header per interface file, in a folder holding nothing else, and an INTERFACE
# target fsw_iface_<name> that puts it on the include path (fsw/ links these).
set(FAST_RMEM_GENERATED_DIR ${PROJECT_BINARY_DIR}/fsw/include CACHE INTERNAL "")
file(MAKE_DIRECTORY ${FAST_RMEM_GENERATED_DIR})
file(GLOB _fast_interfaces CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/interfaces/*.yaml)
foreach(_yaml IN LISTS _fast_interfaces)
  get_filename_component(_iface ${_yaml} NAME_WE)
  set(_h ${FAST_RMEM_GENERATED_DIR}/${_iface}_rmem.h)
  add_custom_command(OUTPUT ${_h}
                     COMMAND fast_rmem_gen ${_yaml} --header ${_h}
                     DEPENDS fast_rmem_gen ${_yaml}
                     COMMENT "Generating ${_iface}_rmem.h from interfaces/${_iface}.yaml" VERBATIM)
  add_custom_target(fsw_iface_${_iface}_header DEPENDS ${_h})
  add_library(fsw_iface_${_iface} INTERFACE)
  target_include_directories(fsw_iface_${_iface} INTERFACE ${FAST_RMEM_GENERATED_DIR})
  add_dependencies(fsw_iface_${_iface} fsw_iface_${_iface}_header)
endforeach()

# The tests drive the HAL (fsw/hal) as the flight software's side of the block.
fast_test(rmem_test SOURCES rmem_test.cc DEPS FAST::rmem fsw_hal fsw_iface_test_rig LABELS rmem concurrent)
if(TARGET rmem_test)
  target_compile_definitions(rmem_test PRIVATE FAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

# The closed loop: fsw/apps/rate_damping as a process and as a thread, through the
# spacecraft's bridge (src/fast/spacecraft/rmem_bridge.h).
fast_test(fsw_closed_loop_test SOURCES closed_loop_test.cc DEPS FAST::spacecraft_rmem fsw_app_rate_damping LABELS rmem concurrent)
if(TARGET fsw_closed_loop_test)
  target_compile_definitions(fsw_closed_loop_test PRIVATE FAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                          FSW_RATE_DAMPING="$<TARGET_FILE:rate_damping>")
  add_dependencies(fsw_closed_loop_test rate_damping)
endif()

# The PowerPC build of the flight software under qemu-ppc: byte order, the closed loop,
# a killed process. Label ppc; skips without the cross compiler or qemu-ppc (cmake/FswPpc.cmake;
# a configure error under FAST_REQUIRE_ALL).
fast_test(ppc_test SOURCES ppc_test.cc DEPS FAST::spacecraft_rmem fsw_app_rate_damping LABELS ppc rmem concurrent)
if(TARGET ppc_test)
  if(FAST_FSW_PPC)
    set(_ppc_built 1)
  else()
    set(_ppc_built 0)
  endif()
  target_compile_definitions(ppc_test PRIVATE FAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                              FSW_RATE_DAMPING="$<TARGET_FILE:rate_damping>"
                                              FSW_BYTE_ORDER="$<TARGET_FILE:fsw_byte_order>"
                                              FAST_FSW_PPC_DIR="${FAST_FSW_PPC_DIR}" FAST_FSW_PPC_BUILT=${_ppc_built}
                                              FAST_QEMU_PPC="${FAST_QEMU_PPC_PATH}")
  add_dependencies(ppc_test rate_damping fsw_byte_order)
  if(FAST_FSW_PPC)
    add_dependencies(ppc_test fsw_ppc)
  endif()
endif()

# The flight software's critical data store: the cds key of interface files, the HAL's save and
# restore, block images and a program resumed from one (cds_test); the same across the host and
# the PowerPC builds (cds_ppc_test, label ppc). tests/support holds their driver.
fast_test(cds_test SOURCES cds_test.cc DEPS FAST::rmem fsw_hal fsw_iface_test_rig fsw_cds_probe fsw_app_rate_damping
                                         fsw_app_fct_formation fsw_app_tpf_formation LABELS rmem)
if(TARGET cds_test)
  target_compile_definitions(cds_test PRIVATE FAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                              FSW_CDS_PROBE="$<TARGET_FILE:cds_probe>"
                                              FSW_RATE_DAMPING="$<TARGET_FILE:rate_damping>"
                                              FSW_FCT_FORMATION="$<TARGET_FILE:fct_formation>"
                                              FSW_TPF_FORMATION="$<TARGET_FILE:tpf_formation>")
  add_dependencies(cds_test cds_probe rate_damping fct_formation tpf_formation)
endif()
fast_test(cds_ppc_test SOURCES cds_ppc_test.cc DEPS FAST::rmem fsw_hal fsw_iface_test_rig fsw_cds_probe
                                                 fsw_app_fct_formation fsw_app_tpf_formation LABELS "ppc;rmem")
if(TARGET cds_ppc_test)
  if(FAST_FSW_PPC)
    set(_ppc_built 1)
  else()
    set(_ppc_built 0)
  endif()
  target_compile_definitions(cds_ppc_test PRIVATE FAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                  FAST_FSW_PPC_DIR="${FAST_FSW_PPC_DIR}"
                                                  FAST_FSW_PPC_BUILT=${_ppc_built} FAST_QEMU_PPC="${FAST_QEMU_PPC_PATH}")
  if(FAST_FSW_PPC)
    add_dependencies(cds_ppc_test fsw_ppc)
  endif()
endif()

# The flight software for the flight processor: when Debian's PowerPC cross compiler is
# installed (scripts/packages.d/ppc.list), fsw/ is built a second time, as a project of its own
# (ExternalProject, toolchain cmake/powerpc-linux-gnu.cmake), into static 32-bit big-endian
# PowerPC executables in <build>/fsw/ppc:
#   fsw-ppc PROGRAM ARGS...   every fsw_app program, chosen by name through the registry
#                             (`fast run` starts it under qemu-ppc for `fsw: {arch: ppc}`)
#   fsw_byte_order, fsw_math_test   the PowerPC halves of the byte-order and math tests
# Included from the top-level CMakeLists.txt before src/ so the run layer knows where they are:
#   FAST_FSW_PPC           ON when the PowerPC build is made
#   FAST_FSW_PPC_DIR       its output folder
#   FAST_FSW_PPC_PROGRAM   the multi-program binary
#   FAST_QEMU_PPC_PATH     qemu-ppc (user mode), or empty
# FAST_FSW_PPC_BUILD=OFF skips it even with the compiler there. A missing part is a configure error
# under FAST_REQUIRE_ALL (fast_optional_missing, cmake/FastTargets.cmake).
option(FAST_FSW_PPC_BUILD "Build the flight software for PowerPC when powerpc-linux-gnu-gcc is found" ON)
find_program(FAST_PPC_CC NAMES powerpc-linux-gnu-gcc DOC "PowerPC cross compiler (gcc-powerpc-linux-gnu)")
find_program(FAST_QEMU_PPC NAMES qemu-ppc qemu-ppc-static DOC "qemu user-mode emulator for 32-bit PowerPC (qemu-user)")
set(FAST_QEMU_PPC_PATH "")
if(FAST_QEMU_PPC)
  set(FAST_QEMU_PPC_PATH ${FAST_QEMU_PPC})
endif()
set(FAST_FSW_PPC OFF)
set(FAST_FSW_PPC_DIR ${PROJECT_BINARY_DIR}/fsw/ppc)
set(FAST_FSW_PPC_PROGRAM ${FAST_FSW_PPC_DIR}/fsw-ppc)
if(NOT FAST_FSW_PPC_BUILD)
  fast_optional_missing("FSW for PowerPC" "FAST_FSW_PPC_BUILD is OFF: the ppc tests will skip")
elseif(NOT FAST_PPC_CC)
  fast_optional_missing("FSW for PowerPC" "no powerpc-linux-gnu-gcc (packages gcc-powerpc-linux-gnu and "
                        "libc6-dev-powerpc-cross, scripts/packages.d/ppc.list): the ppc tests will skip")
else()
  # The compiler alone cannot link: the static C library comes with libc6-dev-powerpc-cross.
  set(_probe ${PROJECT_BINARY_DIR}/CMakeFiles/fsw_ppc_probe)
  file(WRITE ${_probe}.c "#include <stdio.h>\n#include <math.h>\nint main(void) { printf(\"%f\", sqrt(2.0)); return 0; }\n")
  execute_process(COMMAND ${FAST_PPC_CC} -static ${_probe}.c -o ${_probe} -lm RESULT_VARIABLE _rc
                  OUTPUT_VARIABLE _out ERROR_VARIABLE _out)
  if(NOT _rc EQUAL 0)
    fast_optional_missing("FSW for PowerPC" "${FAST_PPC_CC} cannot link a static program (package "
                          "libc6-dev-powerpc-cross, scripts/packages.d/ppc.list): ${_out}")
  else()
    set(FAST_FSW_PPC ON)
    if(FAST_QEMU_PPC)
      message(STATUS "FSW for PowerPC: ${FAST_FSW_PPC_PROGRAM} (${FAST_PPC_CC}), run under ${FAST_QEMU_PPC_PATH}")
    else()
      fast_optional_missing("qemu-ppc" "no qemu-ppc (package qemu-user, scripts/packages.d/ppc.list): "
                            "${FAST_FSW_PPC_PROGRAM} is built but the ppc tests will skip")
    endif()
  endif()
endif()

# fsw_ppc_build(): the ExternalProject, called at the end of fsw/CMakeLists.txt (the generated
# register headers and the list of interfaces are known by then).
function(fsw_ppc_build)
  if(NOT FAST_FSW_PPC)
    return()
  endif()
  include(ExternalProject)
  file(GLOB _ifaces CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/interfaces/*.yaml)
  set(_deps "")
  foreach(_y IN LISTS _ifaces)
    get_filename_component(_n ${_y} NAME_WE)
    list(APPEND _deps fsw_iface_${_n}_header)
  endforeach()
  ExternalProject_Add(fsw_ppc
    SOURCE_DIR ${PROJECT_SOURCE_DIR}/fsw
    BINARY_DIR ${FAST_FSW_PPC_DIR}
    CMAKE_CACHE_ARGS -DFSW_APPS_EXCLUDE:STRING=${FSW_APPS_EXCLUDE}
    CMAKE_ARGS -DCMAKE_TOOLCHAIN_FILE=${PROJECT_SOURCE_DIR}/cmake/powerpc-linux-gnu.cmake
               -DCMAKE_C_COMPILER=${FAST_PPC_CC}
               -DCMAKE_BUILD_TYPE=${CMAKE_BUILD_TYPE}
               -DFAST_WERROR=${FAST_WERROR}
               -DFSW_GENERATED_DIR=${FAST_RMEM_GENERATED_DIR}
               -DFSW_INTERFACES_DIR=${PROJECT_SOURCE_DIR}/interfaces
    INSTALL_COMMAND ""
    BUILD_ALWAYS ON  # the sources are this tree's: let the inner build decide what changed
    BUILD_BYPRODUCTS ${FAST_FSW_PPC_PROGRAM} ${FAST_FSW_PPC_DIR}/fsw_byte_order ${FAST_FSW_PPC_DIR}/fsw_math_test
    USES_TERMINAL_BUILD ON)
  if(_deps)
    add_dependencies(fsw_ppc ${_deps})
  endif()
endfunction()

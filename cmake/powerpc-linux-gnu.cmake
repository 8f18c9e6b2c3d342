# CMake toolchain file: 32-bit big-endian PowerPC Linux (Debian's gcc-powerpc-linux-gnu and
# libc6-dev-powerpc-cross), static executables for qemu-ppc or a PowerPC 750-class board.
# Used by cmake/FswPpc.cmake for the flight software's PowerPC build.
#
# Floating point: hardware double precision (the 750's FPU), -mcpu=750 (no fsqrt, no AltiVec: the
# flight processor of the paper), and -ffp-contract=off so the compiler never fuses a multiply and
# an add into fmadd (the host build sets the same: fsw/CMakeLists.txt), FLT_EVAL_METHOD 0 like
# x86-64 SSE2: every double operation rounded once, as on the host.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR powerpc)
set(FAST_PPC_TRIPLE powerpc-linux-gnu)
if(NOT CMAKE_C_COMPILER)
  set(CMAKE_C_COMPILER ${FAST_PPC_TRIPLE}-gcc)
endif()
set(CMAKE_C_FLAGS_INIT "-mcpu=750 -mhard-float -mbig-endian -ffp-contract=off")
set(CMAKE_EXE_LINKER_FLAGS_INIT "-static")
set(CMAKE_FIND_ROOT_PATH /usr/${FAST_PPC_TRIPLE})
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
# try_compile links static executables too (no shared libc needed at configure time).
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

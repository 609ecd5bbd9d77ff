# Cross-compilation for 64-bit ARM Linux with Debian's g++-aarch64-linux-gnu.
#
#   cmake -S . -B build/aarch64 -G Ninja -DCMAKE_TOOLCHAIN_FILE=toolchains/aarch64-linux-gnu.cmake \
#         [-DRTOC_AARCH64_CPU=cortex-a78ae|cortex-a76|cortex-a57|cortex-a53|generic]
#
# RTOC_AARCH64_CPU picks -mcpu (default: generic armv8-a). The sysroot defaults to
# Debian's multiarch cross root /usr/aarch64-linux-gnu; set CMAKE_SYSROOT for a
# board image instead. Executables run under qemu-aarch64 when it is installed
# (Debian qemu-user), so ctest works on the build machine.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)

set(RTOC_AARCH64_TRIPLE aarch64-linux-gnu)
set(CMAKE_C_COMPILER ${RTOC_AARCH64_TRIPLE}-gcc)
set(CMAKE_CXX_COMPILER ${RTOC_AARCH64_TRIPLE}-g++)

set(RTOC_AARCH64_CPU "generic" CACHE STRING "Target CPU for -mcpu (generic = -march=armv8-a)")
if(RTOC_AARCH64_CPU STREQUAL "generic")
  set(CMAKE_CXX_FLAGS_INIT "-march=armv8-a")
else()
  set(CMAKE_CXX_FLAGS_INIT "-mcpu=${RTOC_AARCH64_CPU}")
endif()

if(NOT CMAKE_FIND_ROOT_PATH)
  set(CMAKE_FIND_ROOT_PATH /usr/${RTOC_AARCH64_TRIPLE})
endif()
# Programs from the host; libraries, headers and packages from the target root.
# Header-only dependencies installed for the host (Eigen) are architecture
# independent, so /usr is searched for packages as well.
list(APPEND CMAKE_FIND_ROOT_PATH /usr)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
set(CMAKE_LIBRARY_ARCHITECTURE ${RTOC_AARCH64_TRIPLE})

find_program(RTOC_QEMU_AARCH64 qemu-aarch64)
if(RTOC_QEMU_AARCH64)
  # -L: the cross C library's root (the target's dynamic loader and libc).
  set(CMAKE_CROSSCOMPILING_EMULATOR ${RTOC_QEMU_AARCH64} -L /usr/${RTOC_AARCH64_TRIPLE})
  # RTOC_AARCH64_MULTIARCH_LIBS (preset aarch64-bench): target libraries installed through
  # Debian multiarch (libbenchmark-dev:arm64) live in /usr/lib/<triple>, outside that root.
  # Only then: that directory also holds the multiarch libc6:arm64, which must not replace
  # the cross root's C library for the other binaries.
  if(RTOC_AARCH64_MULTIARCH_LIBS)
    list(APPEND CMAKE_CROSSCOMPILING_EMULATOR -E LD_LIBRARY_PATH=/usr/lib/${RTOC_AARCH64_TRIPLE})
  endif()
endif()

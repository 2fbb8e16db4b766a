# Cross-compilation for the NVIDIA Jetson Xavier NX (Carmel cores, ARMv8.2-A; JetPack 5).
#
#   cmake -S cpp -B build/jetson -DCMAKE_TOOLCHAIN_FILE=toolchains/aarch64-jetson-xavier-nx.cmake \
#         [-DCMAKE_SYSROOT=/path/to/jetpack/rootfs]
#
# Without a sysroot, libraries are searched in the host's aarch64 multiarch paths.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)

set(HEXGUIDE_CROSS_PREFIX "aarch64-linux-gnu-" CACHE STRING "Prefix of the cross compiler")
set(CMAKE_C_COMPILER ${HEXGUIDE_CROSS_PREFIX}gcc)
set(CMAKE_CXX_COMPILER ${HEXGUIDE_CROSS_PREFIX}g++)

# GCC 12 has no -mcpu=carmel; the Xavier NX implements ARMv8.2-A.
set(CMAKE_C_FLAGS_INIT "-march=armv8.2-a")
set(CMAKE_CXX_FLAGS_INIT "-march=armv8.2-a")

if(CMAKE_SYSROOT)
  set(CMAKE_FIND_ROOT_PATH ${CMAKE_SYSROOT})
endif()
# Programs from the host, headers and libraries from the target.
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)

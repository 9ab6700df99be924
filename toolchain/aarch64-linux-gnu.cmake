# Cross-compiling for aarch64 (docs/cross-compiling.md): Debian's cross compiler
# (crossbuild-essential-arm64) against a root of Debian 12 arm64 packages that
# `tools/setup.sh --cross-arm64` extracts with mmdebstrap (--variant=extract: nothing is installed
# or run). Not multiarch on the host: Debian 12's libompl-dev and libompl16 are not multi-arch
# co-installable, so their arm64 builds cannot sit beside the amd64 ones the native build needs.
#   tools/setup.sh --cross-arm64 && tools/dev build aarch64
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)
set(CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu)
# GCC notes on aarch64 that passing std::pair changed ABI in GCC 10.1: every object here and
# every arm64 library it links is built by GCC 12, so the note is noise in the build log.
set(CMAKE_CXX_FLAGS_INIT "-Wno-psabi")

if(DEFINED ENV{FORKLIFT_ARM64_SYSROOT})
  set(FORKLIFT_ARM64_SYSROOT "$ENV{FORKLIFT_ARM64_SYSROOT}")
elseif(NOT FORKLIFT_ARM64_SYSROOT)
  set(FORKLIFT_ARM64_SYSROOT /var/cache/forklift/arm64-sysroot)
endif()
if(NOT EXISTS "${FORKLIFT_ARM64_SYSROOT}/usr/lib/aarch64-linux-gnu/libompl.so")
  message(FATAL_ERROR "no arm64 root at ${FORKLIFT_ARM64_SYSROOT}: run tools/setup.sh --cross-arm64 "
                      "(or set FORKLIFT_ARM64_SYSROOT)")
endif()
set(CMAKE_SYSROOT "${FORKLIFT_ARM64_SYSROOT}")
set(CMAKE_FIND_ROOT_PATH "${FORKLIFT_ARM64_SYSROOT}")
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
# The host's pkg-config, reading only the root's .pc files and prefixing their paths with it.
set(PKG_CONFIG_EXECUTABLE pkg-config CACHE FILEPATH "pkg-config")
set(ENV{PKG_CONFIG_DIR} "")
set(ENV{PKG_CONFIG_LIBDIR}
    "${FORKLIFT_ARM64_SYSROOT}/usr/lib/aarch64-linux-gnu/pkgconfig:${FORKLIFT_ARM64_SYSROOT}/usr/share/pkgconfig")
set(ENV{PKG_CONFIG_SYSROOT_DIR} "${FORKLIFT_ARM64_SYSROOT}")
# ctest and gtest_discover_tests run the cross-built binaries under user-mode emulation, with
# the root's dynamic loader and libraries.
set(CMAKE_CROSSCOMPILING_EMULATOR qemu-aarch64-static;-L;${FORKLIFT_ARM64_SYSROOT})

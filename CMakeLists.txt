cmake_minimum_required(VERSION 3.25)
project(forkliftd VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(FORKLIFT_WERROR "Treat warnings as errors" OFF)
option(FORKLIFT_BUILD_TESTS "Build the tests" ON)
option(FORKLIFT_BUILD_BENCH "Build the benchmarks" ON)
set(FORKLIFT_SANITIZE "" CACHE STRING "Sanitizers: '', 'address,undefined' or 'thread'")
# Unity builds: each target's sources compiled eight at a time, so the heavy headers (CLI11,
# nlohmann-json, toml++, Eigen, GoogleTest) are parsed, and their inline code generated, once a
# batch instead of once a file (docs/ci.md has the measurement). The release, sanitizer and
# aarch64 presets use them; the debug preset and the safety gates compile file by file, which
# also checks that every file includes what it uses.
option(FORKLIFT_UNITY_BUILD "Compile each target's sources in batches (unity build)" OFF)
if(FORKLIFT_UNITY_BUILD)
  set(CMAKE_UNITY_BUILD ON)
  set(CMAKE_UNITY_BUILD_BATCH_SIZE 8)
endif()

include(cmake/warnings.cmake)

find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(ZLIB REQUIRED)  # crc32() of the recording frames (src/record)
find_package(ompl REQUIRED)  # Reeds-Shepp curves of the manoeuvre planner (src/control)
if(CMAKE_SYSROOT)
  # OMPL's config names its include directories and Boost libraries by absolute paths of the
  # system it was built for; in a cross build that system is the sysroot.
  list(TRANSFORM OMPL_INCLUDE_DIRS REPLACE "^/usr/" "${CMAKE_SYSROOT}/usr/")
  list(TRANSFORM OMPL_LIBRARIES REPLACE "^/usr/" "${CMAKE_SYSROOT}/usr/")
endif()
pkg_check_modules(GPIOD REQUIRED IMPORTED_TARGET libgpiod)
pkg_check_modules(MODBUS REQUIRED IMPORTED_TARGET libmodbus)
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)

configure_file(cmake/version.hpp.in ${PROJECT_BINARY_DIR}/generated/forklift_version.hpp @ONLY)

# Layers, bottom up: an arrow only points down (docs/architecture.md).
add_subdirectory(hal)
add_subdirectory(drivers)
add_subdirectory(src)
add_subdirectory(tools)

include(cmake/packaging.cmake)

if(FORKLIFT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

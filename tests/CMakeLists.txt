find_package(GTest REQUIRED)
include(GoogleTest)

# forklift_test(NAME [CONCURRENT] SOURCES... LIBS ... LABELS ...): one GoogleTest binary, its
# tests registered with ctest. CONCURRENT marks a binary whose tests run threads or processes of
# their own (servers, sessions, the daemon): the ThreadSanitizer stage of tools/dev test builds
# those (target concurrent_tests) and runs them (label "concurrent"); the single-threaded
# algorithm tests have nothing for it to find.
function(forklift_test name)
  cmake_parse_arguments(T "CONCURRENT" "" "SOURCES;LIBS;LABELS" ${ARGN})
  # Never empty: an empty value would drop out of PROPERTIES and make "ENVIRONMENT" the label.
  if(NOT T_LABELS)
    set(T_LABELS unit)
  endif()
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gmock GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE FORKLIFT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "${T_LABELS}"
                       ENVIRONMENT "FORKLIFT_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
  if(T_CONCURRENT)
    set_property(GLOBAL APPEND PROPERTY FORKLIFT_CONCURRENT_TESTS ${name})
    # A second label cannot go through gtest_discover_tests' PROPERTIES (its list is flattened
    # into the post-build command line, and "unit;concurrent" arrives as two arguments that
    # shift every property after them). A test include file that ctest reads after the
    # discovered list sets both labels on each discovered test instead.
    list(APPEND T_LABELS concurrent)
    set(labels_file ${CMAKE_CURRENT_BINARY_DIR}/${name}_labels.cmake)
    file(WRITE ${labels_file}
         "foreach(test IN LISTS ${name}_TESTS)\n"
         "  set_tests_properties(\"\${test}\" PROPERTIES LABELS \"${T_LABELS}\")\n"
         "endforeach()\n")
    set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${labels_file})
  endif()
endfunction()

add_subdirectory(unit)
add_subdirectory(integration)
add_subdirectory(kernel)
add_custom_target(concurrent_tests)
get_property(concurrent_tests GLOBAL PROPERTY FORKLIFT_CONCURRENT_TESTS)
add_dependencies(concurrent_tests ${concurrent_tests})
if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  add_subdirectory(fuzz)
endif()
if(FORKLIFT_BUILD_BENCH)
  add_subdirectory(bench)
endif()

# The systemd unit: verified and its exposure score bounded (systemd-analyze, offline).
add_test(NAME systemd_unit_verify
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/systemd_verify.sh ${PROJECT_SOURCE_DIR} $<TARGET_FILE:forkliftd>)
set_tests_properties(systemd_unit_verify PROPERTIES LABELS "systemd")

# The Debian package: built with cpack from this tree, its contents, Depends and maintainer
# scripts checked, lintian clean, the packaged daemon run on the packaged sim.toml.
if(CMAKE_CROSSCOMPILING AND CMAKE_SYSTEM_PROCESSOR STREQUAL "aarch64")
  set(FORKLIFT_DEB_ARCH arm64)
else()
  execute_process(COMMAND dpkg --print-architecture OUTPUT_VARIABLE FORKLIFT_DEB_ARCH
                  OUTPUT_STRIP_TRAILING_WHITESPACE)
endif()
add_test(NAME debian_package
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/packaging/check_deb.sh ${PROJECT_BINARY_DIR}
                 ${PROJECT_VERSION} ${FORKLIFT_DEB_ARCH})
set_tests_properties(debian_package PROPERTIES LABELS "package" TIMEOUT 300)
# The package in a booted Debian 12 guest (mmdebstrap, qemu-system-x86_64): systemd's view of it.
# Alone, because a starved guest (no KVM) misses its deadlines.
if(FORKLIFT_DEB_ARCH STREQUAL "amd64")
  add_test(NAME vm_boot_amd64
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/packaging/vm_boot.sh ${PROJECT_BINARY_DIR}
                   ${PROJECT_VERSION})
  set_tests_properties(vm_boot_amd64 PROPERTIES LABELS "vm" TIMEOUT 1200 RUN_SERIAL TRUE
                                                SKIP_RETURN_CODE 77)
endif()

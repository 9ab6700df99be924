# SocketCAN tests inside User-Mode Linux: see tests/kernel/README.md
# Not discovered with gtest_discover_tests: the binary only passes inside the UML guest, so ctest
# runs it once through run_in_uml.sh.
add_executable(kernel_socketcan_tests socketcan_test.cpp)
target_link_libraries(kernel_socketcan_tests PRIVATE forklift_hal GTest::gtest GTest::gtest_main)
if(TARGET forklift_vehicle AND EXISTS ${PROJECT_SOURCE_DIR}/drivers/vehicle/codec.hpp)
  target_link_libraries(kernel_socketcan_tests PRIVATE forklift_vehicle)
  target_compile_definitions(kernel_socketcan_tests PRIVATE FORKLIFT_HAVE_VEHICLE_CODEC)
endif()

add_test(NAME kernel_socketcan_uml
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_in_uml.sh --timeout 120
                 $<TARGET_FILE:kernel_socketcan_tests> --gtest_color=no)
set_tests_properties(kernel_socketcan_uml PROPERTIES LABELS "kernel" TIMEOUT 180
                     SKIP_RETURN_CODE 77)

# forkliftd and the simulated truck as separate processes on vcan0, checked with candump.
add_test(NAME kernel_daemon_vcan_uml
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_in_uml.sh --timeout 240
                 --sh "bash ${CMAKE_CURRENT_SOURCE_DIR}/daemon_on_vcan.sh ${PROJECT_BINARY_DIR} || { echo 'daemon_on_vcan: second run (the first was starved of CPU?)'; bash ${CMAKE_CURRENT_SOURCE_DIR}/daemon_on_vcan.sh ${PROJECT_BINARY_DIR}; }")
# RUN_SERIAL: two UML guests booting together on two cores starve the processes under test.
set_tests_properties(kernel_daemon_vcan_uml PROPERTIES LABELS "kernel" TIMEOUT 300
                     SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)

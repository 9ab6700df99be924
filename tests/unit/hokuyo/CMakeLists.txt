file(GLOB HOKUYO_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
list(FILTER HOKUYO_TEST_SOURCES EXCLUDE REGEX ".*/lidar_cli_test\\.cpp$")
forklift_test(unit_hokuyo CONCURRENT
  SOURCES ${HOKUYO_TEST_SOURCES} scripted_device.cpp
  LIBS forklift_hokuyo forklift_hal_fake forklift_core
  LABELS hokuyo)
target_include_directories(unit_hokuyo PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})

# forkliftctl lidar, run as a process against the scripted device (TCP loopback and pty).
forklift_test(unit_hokuyo_cli CONCURRENT
  SOURCES lidar_cli_test.cpp scripted_device.cpp
  LIBS forklift_hokuyo forklift_hal_fake nlohmann_json::nlohmann_json
  LABELS hokuyo)
target_include_directories(unit_hokuyo_cli PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(unit_hokuyo_cli PRIVATE FORKLIFTCTL_PATH="$<TARGET_FILE:forkliftctl>")
add_dependencies(unit_hokuyo_cli forkliftctl)

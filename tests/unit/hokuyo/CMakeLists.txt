file(GLOB HOKUYO_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
list(FILTER HOKUYO_TEST_SOURCES EXCLUDE REGEX ".*/lidar_cli_test\\.cpp$")
forklift_test(unit_hokuyo
  SOURCES ${HOKUYO_TEST_SOURCES} scripted_device.cpp
  LIBS forklift_hokuyo forklift_hal_fake
  LABELS hokuyo)
target_include_directories(unit_hokuyo PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})

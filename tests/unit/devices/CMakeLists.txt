file(GLOB UNIT_DEVICES_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
forklift_test(unit_devices
  SOURCES ${UNIT_DEVICES_SOURCES}
  LIBS forklift_estop forklift_mast_sensor forklift_sim forklift_hal forklift_hal_fake
  LABELS devices)

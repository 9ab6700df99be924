file(GLOB UNIT_HAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
forklift_test(unit_hal CONCURRENT
  SOURCES ${UNIT_HAL_SOURCES}
  LIBS forklift_hal forklift_hal_fake
  LABELS unit)

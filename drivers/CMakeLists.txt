file(GLOB VEHICLE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/vehicle/*.cpp)
forklift_layer(forklift_vehicle
  SOURCES ${VEHICLE_SOURCES}
  INCLUDE_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
  PUBLIC_LIBS forklift_hal)
target_compile_definitions(forklift_vehicle PUBLIC
  FORKLIFT_DBC_PATH="${CMAKE_CURRENT_SOURCE_DIR}/vehicle/forklift.dbc")

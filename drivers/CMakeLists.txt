file(GLOB VEHICLE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/vehicle/*.cpp)
forklift_layer(forklift_vehicle
  SOURCES ${VEHICLE_SOURCES}
  INCLUDE_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
  PUBLIC_LIBS forklift_hal)
target_compile_definitions(forklift_vehicle PUBLIC
  FORKLIFT_DBC_PATH="${CMAKE_CURRENT_SOURCE_DIR}/vehicle/forklift.dbc")

file(GLOB HOKUYO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/hokuyo/*.cpp)
if(HOKUYO_SOURCES)
  forklift_layer(forklift_hokuyo
    SOURCES ${HOKUYO_SOURCES}
    INCLUDE_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
    PUBLIC_LIBS forklift_hal)
else()
  add_library(forklift_hokuyo INTERFACE)
  target_include_directories(forklift_hokuyo INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(forklift_hokuyo INTERFACE forklift_hal forklift_options)
endif()

file(GLOB ESTOP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/estop/*.cpp)
forklift_layer(forklift_estop
  SOURCES ${ESTOP_SOURCES}
  INCLUDE_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
  PUBLIC_LIBS forklift_hal)

file(GLOB MAST_SENSOR_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/mast_sensor/*.cpp)
if(MAST_SENSOR_SOURCES)
  forklift_layer(forklift_mast_sensor
    SOURCES ${MAST_SENSOR_SOURCES}
    INCLUDE_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
    PUBLIC_LIBS forklift_hal)
endif()

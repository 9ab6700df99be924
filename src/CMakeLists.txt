# src/ layers; headers are included as "core/x.hpp", "sim/y.hpp", ... from this folder.
# geometry: planar poses and the vehicle -> carriage -> sensor chain, shared by sim and estimation.
file(GLOB GEOMETRY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/geometry/*.cpp)
forklift_layer(forklift_geometry
  SOURCES ${GEOMETRY_SOURCES}
  INCLUDE_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
  PUBLIC_LIBS Eigen3::Eigen)

file(GLOB CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/core/*.cpp)
forklift_layer(forklift_core
  SOURCES ${CORE_SOURCES}
  INCLUDE_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
  PUBLIC_LIBS forklift_hal forklift_geometry Threads::Threads fmt::fmt)

file(GLOB PERCEPTION_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/perception/*.cpp)
if(PERCEPTION_SOURCES)
  forklift_layer(forklift_perception
    SOURCES ${PERCEPTION_SOURCES}
    INCLUDE_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
    PUBLIC_LIBS forklift_hokuyo forklift_core Eigen3::Eigen
    PRIVATE_LIBS nlohmann_json::nlohmann_json)
else()
  add_library(forklift_perception INTERFACE)
  target_include_directories(forklift_perception INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(forklift_perception INTERFACE forklift_hokuyo forklift_core Eigen3::Eigen)
endif()

# record: framed files, the scan codec and rotated segments of forkliftd --record
# (docs/recording.md).
file(GLOB RECORD_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/record/*.cpp)
forklift_layer(forklift_record
  SOURCES ${RECORD_SOURCES}
  INCLUDE_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
  PUBLIC_LIBS forklift_hokuyo forklift_hal
  PRIVATE_LIBS ZLIB::ZLIB)

# safety: the supervisor, a layer of its own above the vehicle messages only, so its gates
# (tools/coverage_safety.sh, tools/mutate_safety.py) build it and its tests and nothing else.
file(GLOB SAFETY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/safety/*.cpp)
forklift_layer(forklift_safety
  SOURCES ${SAFETY_SOURCES}
  INCLUDE_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
  PUBLIC_LIBS forklift_vehicle)

file(GLOB ESTIMATION_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/estimation/*.cpp)
file(GLOB CONTROL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/control/*.cpp)
forklift_layer(forklift_control
  SOURCES ${ESTIMATION_SOURCES} ${CONTROL_SOURCES}
  INCLUDE_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
  PUBLIC_LIBS forklift_perception forklift_core forklift_vehicle Eigen3::Eigen
  PRIVATE_LIBS ${OMPL_LIBRARIES})
# OMPL stays inside control's .cpp files (no header of ours includes it), as SYSTEM so its headers
# are not held to the project's warnings.
target_include_directories(forklift_control SYSTEM PRIVATE ${OMPL_INCLUDE_DIRS})

# mission: the engagement state machine, above estimation and control.
file(GLOB MISSION_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/mission/*.cpp)
forklift_layer(forklift_mission
  SOURCES ${MISSION_SOURCES}
  INCLUDE_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
  PUBLIC_LIBS forklift_control forklift_perception)

file(GLOB SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/sim/*.cpp)
forklift_layer(forklift_sim
  SOURCES ${SIM_SOURCES}
  INCLUDE_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
  PUBLIC_LIBS forklift_core forklift_vehicle forklift_hokuyo forklift_hal forklift_hal_fake
              tomlplusplus::tomlplusplus Eigen3::Eigen)
target_link_libraries(forklift_sim PUBLIC forklift_mast_sensor PRIVATE PkgConfig::MODBUS)
# Holds libmodbus contexts in a type of the file's anonymous namespace: compiled on its own in a
# unity build (hal/CMakeLists.txt says why).
set_source_files_properties(sim/sim_mast_sensor.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)

# The default campaign's scenarios, built into the binaries (app/campaign.cpp).
set(CAMPAIGN_SCENARIOS campaign_ground_epal campaign_ground_gma campaign_truck_pickup
                       campaign_truck_place)
set(CAMPAIGN_EMBED "")
list(LENGTH CAMPAIGN_SCENARIOS CAMPAIGN_COUNT)
foreach(name ${CAMPAIGN_SCENARIOS})
  set(file ${PROJECT_SOURCE_DIR}/config/scenarios/${name}.toml)
  file(READ ${file} text)
  string(APPEND CAMPAIGN_EMBED "    {\"${name}\", R\"toml(${text})toml\"},\n")
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${file})
endforeach()
configure_file(${PROJECT_SOURCE_DIR}/cmake/default_campaign.hpp.in
               ${PROJECT_BINARY_DIR}/generated/default_campaign.hpp @ONLY)

file(GLOB APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/app/*.cpp)
list(FILTER APP_SOURCES EXCLUDE REGEX ".*/main_forkliftd\\.cpp$")
forklift_layer(forklift_app
  SOURCES ${APP_SOURCES}
  INCLUDE_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
  PUBLIC_LIBS forklift_mission forklift_control forklift_safety forklift_sim forklift_record forklift_estop forklift_mast_sensor forklift_core
              forklift_hal forklift_hal_fake tomlplusplus::tomlplusplus spdlog::spdlog fmt::fmt nlohmann_json::nlohmann_json)

add_executable(forkliftd app/main_forkliftd.cpp)
target_link_libraries(forkliftd PRIVATE forklift_app CLI11::CLI11)
install(TARGETS forkliftd RUNTIME DESTINATION bin)

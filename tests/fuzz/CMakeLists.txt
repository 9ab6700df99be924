# libFuzzer targets (clang only), one per parser at the daemon's edges. Not part of `all`:
# run_fuzz.sh configures its own clang build directory with FORKLIFT_SANITIZE=
# fuzzer-no-link,address,undefined (so the libraries are instrumented for coverage too), builds
# these and runs each from its corpus in corpus/TARGET.
set(FORKLIFT_FUZZ_TARGETS "" CACHE INTERNAL "")

# forklift_fuzz_target(NAME SOURCES ... LIBS ...)
function(forklift_fuzz_target name)
  cmake_parse_arguments(F "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} EXCLUDE_FROM_ALL ${name}.cpp ${F_SOURCES})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
    ${PROJECT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR}/drivers ${PROJECT_SOURCE_DIR}/hal/include)
  target_link_libraries(${name} PRIVATE forklift_options ${F_LIBS})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer -fno-omit-frame-pointer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  set(FORKLIFT_FUZZ_TARGETS ${FORKLIFT_FUZZ_TARGETS} ${name} CACHE INTERNAL "")
endfunction()

forklift_fuzz_target(fuzz_scip_decoder
  SOURCES ${PROJECT_SOURCE_DIR}/drivers/hokuyo/scip_codec.cpp
          ${PROJECT_SOURCE_DIR}/drivers/hokuyo/scip_decoder.cpp)
forklift_fuzz_target(fuzz_vehicle_codec LIBS forklift_vehicle)
forklift_fuzz_target(fuzz_candump LIBS forklift_vehicle)
forklift_fuzz_target(fuzz_mast_registers LIBS forklift_mast_sensor)
forklift_fuzz_target(fuzz_scan_line
  SOURCES ${PROJECT_SOURCE_DIR}/src/perception/scan_file.cpp
  LIBS forklift_hokuyo nlohmann_json::nlohmann_json Eigen3::Eigen)
forklift_fuzz_target(fuzz_config
  SOURCES ${PROJECT_SOURCE_DIR}/src/app/config.cpp
  LIBS forklift_mast_sensor forklift_hal fmt::fmt tomlplusplus::tomlplusplus Eigen3::Eigen)
forklift_fuzz_target(fuzz_scenario
  SOURCES ${PROJECT_SOURCE_DIR}/src/sim/scenario.cpp
  LIBS forklift_hal fmt::fmt tomlplusplus::tomlplusplus Eigen3::Eigen)
# The request through the daemon's own dispatch into a control loop and the simulated truck.
forklift_fuzz_target(fuzz_command_request
  SOURCES ${PROJECT_SOURCE_DIR}/src/app/command_parsing.cpp
          ${PROJECT_SOURCE_DIR}/src/app/command_dispatch.cpp
          ${PROJECT_SOURCE_DIR}/src/app/control_loop.cpp
          ${PROJECT_SOURCE_DIR}/src/app/autonomy.cpp
  LIBS forklift_mission forklift_safety forklift_sim forklift_estop forklift_mast_sensor
       nlohmann_json::nlohmann_json Eigen3::Eigen)

add_custom_target(fuzz_targets DEPENDS ${FORKLIFT_FUZZ_TARGETS})

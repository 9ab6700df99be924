forklift_test(unit_vehicle
  SOURCES crc8_test.cpp codec_test.cpp counter_test.cpp dbc_file_test.cpp drift_test.cpp
          bus_off_policy_test.cpp
  LIBS forklift_vehicle
  LABELS vehicle)

# The DBC must also load cleanly in a third-party reader. canmatrix is Debian's python3-canmatrix,
# so prefer the system interpreter over a python3 earlier in PATH (pyenv, venv) that lacks it.
find_program(FORKLIFT_SYSTEM_PYTHON3 NAMES python3 HINTS /usr/bin)
if(FORKLIFT_SYSTEM_PYTHON3)
  add_test(NAME vehicle.dbc_loads_in_canmatrix
           COMMAND ${FORKLIFT_SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/check_dbc_canmatrix.py
                   ${PROJECT_SOURCE_DIR}/drivers/vehicle/forklift.dbc)
  set_tests_properties(vehicle.dbc_loads_in_canmatrix PROPERTIES LABELS "unit;vehicle")
endif()

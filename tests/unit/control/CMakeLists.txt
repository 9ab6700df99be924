# Estimation, control and mission: filters and controllers on virtual time (known inputs, known
# answers). Every *_test.cpp of this folder is part of the one binary.
file(GLOB CONTROL_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
forklift_test(unit_control
  SOURCES ${CONTROL_TEST_SOURCES}
  LIBS forklift_mission forklift_control forklift_sim
  LABELS unit)

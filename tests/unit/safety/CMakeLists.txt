forklift_test(unit_safety
  SOURCES supervisor_test.cpp
  LIBS forklift_control
  LABELS safety)

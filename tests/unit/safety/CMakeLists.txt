forklift_test(unit_safety
  SOURCES supervisor_test.cpp
  LIBS forklift_safety
  LABELS safety)

forklift_test(unit_sim
  SOURCES forklift_model_test.cpp dbw_gateway_test.cpp
  LIBS forklift_sim
  LABELS unit)

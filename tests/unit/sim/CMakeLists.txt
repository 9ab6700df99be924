forklift_test(unit_sim CONCURRENT
  SOURCES forklift_model_test.cpp dbw_gateway_test.cpp scenario_test.cpp ray_caster_test.cpp
          lidar_model_test.cpp sim_hokuyo_test.cpp sim_hokuyo_server_test.cpp pallet_world_test.cpp
          scene_conditions_test.cpp
  LIBS forklift_sim
  LABELS unit)

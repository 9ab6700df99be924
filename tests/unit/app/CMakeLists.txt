forklift_test(unit_app CONCURRENT
  SOURCES config_test.cpp bench_commander_test.cpp odometry_test.cpp command_server_test.cpp
          duration_test.cpp vehicle_link_test.cpp candump_log_test.cpp watchdog_gate_test.cpp
          campaign_report_test.cpp config_edit_test.cpp perception_eval_test.cpp
          logging_test.cpp recording_test.cpp
  LIBS forklift_app
  LABELS unit)

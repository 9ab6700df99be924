file(GLOB INTEGRATION_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(INTEGRATION_SOURCES)
  forklift_test(integration_tests SOURCES ${INTEGRATION_SOURCES} LIBS forklift_app LABELS integration)
  target_compile_definitions(integration_tests PRIVATE
    FORKLIFTD_BIN="$<TARGET_FILE:forkliftd>" FORKLIFTCTL_BIN="$<TARGET_FILE:forkliftctl>")
  add_dependencies(integration_tests forkliftd forkliftctl)
endif()

file(GLOB INTEGRATION_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
# Whole missions on virtual time take minutes in a debug build and tens of minutes under the
# sanitizers: they are their own binary, label "campaign", run in the debug stage of tools/dev test.
set(CAMPAIGN_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/campaign_test.cpp
                     ${CMAKE_CURRENT_SOURCE_DIR}/mission_lockstep_test.cpp
                     ${CMAKE_CURRENT_SOURCE_DIR}/record_replay_test.cpp)
list(REMOVE_ITEM INTEGRATION_SOURCES ${CAMPAIGN_SOURCES})
if(INTEGRATION_SOURCES)
  forklift_test(integration_tests CONCURRENT
    SOURCES ${INTEGRATION_SOURCES}
    LIBS forklift_app
    LABELS integration)
  target_compile_definitions(integration_tests PRIVATE
    FORKLIFTD_BIN="$<TARGET_FILE:forkliftd>" FORKLIFTCTL_BIN="$<TARGET_FILE:forkliftctl>")
  add_dependencies(integration_tests forkliftd forkliftctl)
endif()
forklift_test(campaign_tests SOURCES ${CAMPAIGN_SOURCES} LIBS forklift_app LABELS campaign)

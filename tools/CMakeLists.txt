file(GLOB CTL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/forkliftctl/*.cpp)
add_executable(forkliftctl ${CTL_SOURCES})
target_link_libraries(forkliftctl PRIVATE forklift_app CLI11::CLI11)
install(TARGETS forkliftctl RUNTIME DESTINATION bin)

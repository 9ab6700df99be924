# GLPK is a test-only dependency: it solves the primal LP (1) that DISTFIND must match.
find_path(GLPK_INCLUDE_DIR glpk.h REQUIRED)
find_library(GLPK_LIBRARY glpk REQUIRED)
file(GLOB PERCEPTION_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
forklift_test(unit_perception SOURCES ${PERCEPTION_TEST_SOURCES} LIBS forklift_perception ${GLPK_LIBRARY}
              LABELS unit)
target_include_directories(unit_perception PRIVATE ${GLPK_INCLUDE_DIR} ${CMAKE_CURRENT_SOURCE_DIR})

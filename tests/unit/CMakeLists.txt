# One test binary per layer; each folder's own CMakeLists.txt lists its libraries.
foreach(area hal vehicle core sim app control hokuyo perception record safety devices)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()

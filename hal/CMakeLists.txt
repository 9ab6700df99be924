# forklift_hal: the interfaces (include/hal/*.hpp) and the real Linux implementations (linux/).
file(GLOB HAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/linux/*.cpp)
forklift_layer(forklift_hal
  SOURCES ${HAL_SOURCES}
  INCLUDE_DIRS ${CMAKE_CURRENT_SOURCE_DIR}/include
  PUBLIC_LIBS Threads::Threads
  PRIVATE_LIBS PkgConfig::SYSTEMD PkgConfig::GPIOD PkgConfig::MODBUS PkgConfig::LIBUSB util)

# forklift_hal_fake: the fake-device layer (fake/). It moves frames between threads with the
# lock-free ring of include/hal/utility (which every layer uses, as ArduPilot's AP_HAL/utility).
file(GLOB HAL_FAKE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fake/*.cpp)
forklift_layer(forklift_hal_fake
  SOURCES ${HAL_FAKE_SOURCES}
  INCLUDE_DIRS ${CMAKE_CURRENT_SOURCE_DIR}/include
  PUBLIC_LIBS forklift_hal)
# Its endpoint class holds a type of the file's anonymous namespace, which a unity batch (where
# the file is no longer the main file) would have to warn about.
set_source_files_properties(fake/fake_can_bus.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)

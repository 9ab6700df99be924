file(GLOB UNIT_DEVICES_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
list(FILTER UNIT_DEVICES_SOURCES EXCLUDE REGEX ".*/devices_cli_test\\.cpp$")
forklift_test(unit_devices CONCURRENT
  SOURCES ${UNIT_DEVICES_SOURCES}
  LIBS forklift_estop forklift_mast_sensor forklift_sim forklift_hal forklift_hal_fake
  LABELS devices)

# Interoperability with pymodbus (Debian python3-pymodbus). /usr/bin/python3 on purpose: the
# python3 first in PATH may be a pyenv one without Debian's packages.
forklift_test(interop_pymodbus CONCURRENT
  SOURCES pymodbus_interop.cpp
  LIBS forklift_mast_sensor forklift_hal
  LABELS modbus)
target_compile_definitions(interop_pymodbus PRIVATE
  FORKLIFT_SYSTEM_PYTHON="/usr/bin/python3"
  FORKLIFT_PYMODBUS_SERVER="${CMAKE_CURRENT_SOURCE_DIR}/pymodbus_server.py")

# forkliftctl gpio / modbus, run as a process against the simulated mast sensor (TCP and pty).
forklift_test(unit_devices_cli CONCURRENT
  SOURCES devices_cli_test.cpp
  LIBS forklift_sim forklift_mast_sensor forklift_hal
  LABELS devices)
target_compile_definitions(unit_devices_cli PRIVATE FORKLIFTCTL_PATH="$<TARGET_FILE:forkliftctl>")
add_dependencies(unit_devices_cli forkliftctl)

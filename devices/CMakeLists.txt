# Device drivers: can/ (SocketCAN and the virtual bus), robot/ (AgileX base over CAN), rfid/
# (FEIG ISO-Host reader), tls/ (scanner over Modbus TCP + data stream). One library; each
# driver lists its sources in its own devices/src/<driver>/sources.cmake (set
# TLSBIM_DEVICES_<DRIVER>_SOURCES, paths relative to this folder) so that drivers can grow
# independently.
set(TLSBIM_DEVICES_SOURCES src/device_error.cpp)
foreach(driver can robot rfid tls)
  include(${CMAKE_CURRENT_SOURCE_DIR}/src/${driver}/sources.cmake OPTIONAL)
  string(TOUPPER ${driver} DRIVER)
  list(APPEND TLSBIM_DEVICES_SOURCES ${TLSBIM_DEVICES_${DRIVER}_SOURCES})
endforeach()
tlsbim_library(devices
  SOURCES ${TLSBIM_DEVICES_SOURCES}
  DEPS tlsbim::common Threads::Threads
  PRIVATE_DEPS ${TLSBIM_DEVICES_PRIVATE_LIBS})

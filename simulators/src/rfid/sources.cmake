# Simulated FEIG ISO-Host RFID reader: field model and the pty/TCP server.
list(APPEND TLSBIM_SIMULATORS_DEVICE_SOURCES
  src/rfid/rfid_field.cpp
  src/rfid/iso_host_responder.cpp
  src/rfid/rfid_simulator.cpp)

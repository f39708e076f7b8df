# Simulated TLS unit: Modbus TCP server (libmodbus) and data-stream server on loopback.
list(APPEND TLSBIM_SIMULATORS_DEVICE_SOURCES src/tls/tls_unit_simulator.cpp)
list(APPEND TLSBIM_SIMULATORS_PRIVATE_LIBS modbus)

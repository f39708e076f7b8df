# TLS unit: stream codec and register map byte for byte; the driver against the simulated
# unit on loopback (one process).
tlsbim_test(test_devices_tls
  SOURCES test_tls_stream_codec.cpp test_tls_unit.cpp test_tls_modbus_conformance.cpp
  DEPS tlsbim::devices tlsbim::simulators)

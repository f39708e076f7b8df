# TLS unit driver: Modbus TCP control (libmodbus) and the resumable point data stream.
set(TLSBIM_DEVICES_TLS_SOURCES
  src/tls/modbus_request.cpp
  src/tls/register_map.cpp
  src/tls/stream_codec.cpp
  src/tls/modbus_tcp_link.cpp
  src/tls/tcp_socket.cpp
  src/tls/tls_unit.cpp)
list(APPEND TLSBIM_DEVICES_PRIVATE_LIBS modbus)

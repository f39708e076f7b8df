# CAN transports: virtual hub and nodes, SocketCAN's missing-family path.
tlsbim_test(test_devices_can
  SOURCES test_can_hub.cpp test_socket_can.cpp
  DEPS tlsbim::devices)

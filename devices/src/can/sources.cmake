# CAN transports: the CanChannel interface, SocketCAN, the virtual bus (hub + node) and the in-process bus.
set(TLSBIM_DEVICES_CAN_SOURCES
  src/can/can_channel.cpp
  src/can/memory_can_bus.cpp
  src/can/socket_can_channel.cpp
  src/can/virtual_can_channel.cpp
  src/can/virtual_can_hub.cpp)

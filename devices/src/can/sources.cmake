# CAN transports: the CanChannel interface, SocketCAN, and the virtual bus (hub + node).
set(TLSBIM_DEVICES_CAN_SOURCES
  src/can/can_channel.cpp
  src/can/socket_can_channel.cpp
  src/can/virtual_can_channel.cpp
  src/can/virtual_can_hub.cpp)

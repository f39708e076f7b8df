# The AgileX robot base simulator, a peer on the (virtual) CAN bus.
list(APPEND TLSBIM_SIMULATORS_DEVICE_SOURCES src/robot/robot_simulator.cpp)

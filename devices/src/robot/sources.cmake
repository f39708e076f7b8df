# AgileX robot base over CAN: protocol V2 codec and the RobotBase driver.
set(TLSBIM_DEVICES_ROBOT_SOURCES
  src/robot/agilex_codec.cpp
  src/robot/robot_base.cpp)

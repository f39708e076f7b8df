# AgileX protocol V2 codec, and the RobotBase driver against the robot simulator over the
# virtual CAN hub (one process).
tlsbim_test(test_devices_robot
  SOURCES test_agilex_codec.cpp test_robot_base.cpp
  DEPS tlsbim::devices tlsbim::simulators)

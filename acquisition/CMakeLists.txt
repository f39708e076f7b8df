tlsbim_library(acquisition
  SOURCES src/session.cpp src/import.cpp src/journal.cpp src/station_config.cpp src/odometry_anchor.cpp src/scan_session.cpp
  DEPS tlsbim::common tlsbim::devices
  PRIVATE_DEPS yaml-cpp)

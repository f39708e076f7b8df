tlsbim_library(acquisition
  SOURCES src/session.cpp src/import.cpp src/journal.cpp src/station_config.cpp src/odometry_anchor.cpp src/scan_session.cpp src/retry.cpp src/base_tracker.cpp src/tag_inventory.cpp src/station_scanner.cpp src/station_session.cpp src/station_steps.cpp src/drive_step.cpp
  DEPS tlsbim::common tlsbim::devices
  PRIVATE_DEPS yaml-cpp)

# Furniture recognition and pose refinement.
tlsbim_library(furniture
  SOURCES src/candidates.cpp src/recognise.cpp src/room_cloud.cpp src/surface_fit.cpp src/leg_patterns.cpp
  DEPS tlsbim::common tlsbim::processing tlsbim::registration tlsbim::fmdb
  PRIVATE_DEPS opencv_core opencv_imgproc)
target_include_directories(tlsbim_furniture SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})

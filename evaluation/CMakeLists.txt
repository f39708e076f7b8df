# The paper's metrics against ground truth.
tlsbim_library(evaluation
  SOURCES src/metrics_file.cpp src/registration_metrics.cpp src/structure_metrics.cpp src/opening_metrics.cpp src/furniture_metrics.cpp src/error_maps.cpp src/image_files.cpp src/report.cpp
  DEPS tlsbim::common tlsbim::processing tlsbim::scene
  PRIVATE_DEPS opencv_core opencv_imgproc PNG::PNG JPEG::JPEG)
target_include_directories(tlsbim_evaluation SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})

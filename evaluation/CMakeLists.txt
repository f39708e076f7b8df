# The paper's metrics against ground truth.
tlsbim_library(evaluation
  SOURCES src/metrics_file.cpp
  DEPS tlsbim::common tlsbim::processing tlsbim::simulators)

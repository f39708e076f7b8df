tlsbim_library(acquisition
  SOURCES src/session.cpp
  DEPS tlsbim::common tlsbim::devices)

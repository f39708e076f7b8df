# Facilities-management database (SQLite).
tlsbim_library(fmdb
  SOURCES src/database.cpp src/exchange.cpp src/geometry_json.cpp
  DEPS tlsbim::common
  PRIVATE_DEPS SQLite::SQLite3)

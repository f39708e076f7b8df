tlsbim_library(simulators
  SOURCES
    src/building.cpp
    src/furniture_mesh.cpp
    src/geometry2d.cpp
    src/ground_truth.cpp
    src/odometry.cpp
    src/scene.cpp
    src/scene_loader.cpp
    src/scene_mesh.cpp
    src/scene_validation.cpp
    src/tls_simulator.cpp
  DEPS tlsbim::common
  PRIVATE_DEPS yaml-cpp embree)
target_compile_definitions(tlsbim_simulators PRIVATE TLSBIM_SCENE_DIR="${TLSBIM_SCENE_DIR}")

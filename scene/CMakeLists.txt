# The scene model (docs/scenes.md, ../shared/scene-format.md): the simulated site and its
# ground truth, read from YAML and validated; the building's surfaces, meshes, obstacles and
# the odometry and scanner models. Used by the simulators, evaluation and the apps; links no
# simulator (no Embree, no device peers). Namespace tlsbim::sim, as before it moved here.
tlsbim_library(scene
  SOURCES
    src/building.cpp
    src/floor_obstacles.cpp
    src/furniture_mesh.cpp
    src/geometry2d.cpp
    src/ground_truth.cpp
    src/odometry.cpp
    src/scanner_profiles.cpp
    src/scene.cpp
    src/scene_loader.cpp
    src/scene_mesh.cpp
    src/scene_validation.cpp
  DEPS tlsbim::common
  PRIVATE_DEPS yaml-cpp)
target_compile_definitions(tlsbim_scene PRIVATE TLSBIM_SCENE_DIR="${TLSBIM_SCENE_DIR}")

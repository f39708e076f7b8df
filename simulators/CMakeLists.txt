# Device simulators add their sources in src/<device>/sources.cmake (append to
# TLSBIM_SIMULATORS_DEVICE_SOURCES, paths relative to this folder).
set(TLSBIM_SIMULATORS_DEVICE_SOURCES "")
foreach(device robot rfid tls)
  include(${CMAKE_CURRENT_SOURCE_DIR}/src/${device}/sources.cmake OPTIONAL)
endforeach()
tlsbim_library(simulators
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
    src/simulated_session.cpp
    src/site_simulators.cpp
    src/tls_simulator.cpp
    ${TLSBIM_SIMULATORS_DEVICE_SOURCES}
  DEPS tlsbim::common tlsbim::devices
  PRIVATE_DEPS yaml-cpp embree ${TLSBIM_SIMULATORS_PRIVATE_LIBS})
target_compile_definitions(tlsbim_simulators PRIVATE TLSBIM_SCENE_DIR="${TLSBIM_SCENE_DIR}")

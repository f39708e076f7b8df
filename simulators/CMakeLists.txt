# Device simulators add their sources in src/<device>/sources.cmake (append to
# TLSBIM_SIMULATORS_DEVICE_SOURCES, paths relative to this folder).
set(TLSBIM_SIMULATORS_DEVICE_SOURCES "")
foreach(device robot rfid tls)
  include(${CMAKE_CURRENT_SOURCE_DIR}/src/${device}/sources.cmake OPTIONAL)
endforeach()
tlsbim_library(simulators
  SOURCES
    src/simulated_session.cpp
    src/site_simulators.cpp
    src/tls_simulator.cpp
    ${TLSBIM_SIMULATORS_DEVICE_SOURCES}
  DEPS tlsbim::common tlsbim::devices tlsbim::scene
  PRIVATE_DEPS embree ${TLSBIM_SIMULATORS_PRIVATE_LIBS})

# Benchmarks (Google Benchmark): speed targets live here, never in timed unit tests.
add_executable(bench_raycast bench_raycast.cpp)
target_link_libraries(bench_raycast PRIVATE tlsbim::simulators benchmark::benchmark)
target_compile_definitions(bench_raycast PRIVATE TLSBIM_SCENE_DIR="${TLSBIM_SCENE_DIR}")
tlsbim_target_defaults(bench_raycast)

# Room structure on the living room at the default scanner density (issue 3: <= 3 s).
add_executable(bench_structure bench_structure.cpp)
target_link_libraries(bench_structure PRIVATE tlsbim::processing tlsbim::simulators benchmark::benchmark)
target_compile_definitions(bench_structure PRIVATE TLSBIM_SCENE_DIR="${TLSBIM_SCENE_DIR}")
tlsbim_target_defaults(bench_structure)

foreach(part devices_can devices_rfid devices_tls)
  include(${CMAKE_CURRENT_SOURCE_DIR}/${part}.cmake OPTIONAL)
endforeach()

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

# Registration (issue 4): our ICP against PCL GICP and ICP-with-normals on the same pairs;
# the whole living-room registration (<= 5 s on 2 cores).
add_executable(bench_registration bench_registration.cpp)
target_link_libraries(bench_registration PRIVATE tlsbim::registration tlsbim::acquisition tlsbim::simulators benchmark::benchmark
  ${PCL_LIBRARIES})
target_include_directories(bench_registration SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(bench_registration PRIVATE TLSBIM_SCENE_DIR="${TLSBIM_SCENE_DIR}" ${PCL_DEFINITIONS})
tlsbim_target_defaults(bench_registration)
# GCC 12 reports false array-bounds / use-after-free inside PCL's and Eigen's inlined headers.
target_compile_options(bench_registration PRIVATE -Wno-array-bounds -Wno-use-after-free)

foreach(part devices_can devices_rfid devices_tls)
  include(${CMAKE_CURRENT_SOURCE_DIR}/${part}.cmake OPTIONAL)
endforeach()

# A simulated session timed stage by stage with its accuracy (scene, scanner profile, step,
# seed): the density sweep, the profiles and the seeds of issue 10.
add_executable(bench_session bench_session.cpp)
target_link_libraries(bench_session PRIVATE tlsbim::registration tlsbim::processing tlsbim::evaluation tlsbim::simulators)
tlsbim_target_defaults(bench_session)

# Scan files (issue 11): E57 write and read >= 10 M points/s on 2 cores; PCD beside it.
add_executable(bench_point_files bench_e57.cpp)
target_link_libraries(bench_point_files PRIVATE tlsbim::common benchmark::benchmark)
tlsbim_target_defaults(bench_point_files)

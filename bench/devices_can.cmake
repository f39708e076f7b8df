# Frames per second through the virtual CAN hub (issue 5 target: >= 50 k frames/s).
add_executable(bench_can_hub bench_can_hub.cpp)
target_link_libraries(bench_can_hub PRIVATE tlsbim::devices benchmark::benchmark)
tlsbim_target_defaults(bench_can_hub)

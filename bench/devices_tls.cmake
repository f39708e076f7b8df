# TLS data stream throughput over loopback (issue 5: >= 5 M points/s).
add_executable(bench_tls_stream bench_tls_stream.cpp)
target_link_libraries(bench_tls_stream PRIVATE tlsbim::devices tlsbim::simulators benchmark::benchmark)
tlsbim_target_defaults(bench_tls_stream)

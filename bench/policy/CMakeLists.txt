# Policy latency benchmark (also `sensvla bench policy` in full builds).
add_executable(bench_policy bench_policy.cpp)
target_link_libraries(bench_policy PRIVATE sensvla_bench_harness)
sensvla_warnings(bench_policy)

# Policy latency benchmark (also `sensvla bench policy` in full builds).
add_executable(bench_policy bench_policy.cpp)
target_link_libraries(bench_policy PRIVATE sensvla_policy)
target_precompile_headers(bench_policy REUSE_FROM sensvla_pch)
sensvla_warnings(bench_policy)

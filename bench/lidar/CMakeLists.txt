# Lidar path benchmark: pillarisation (fast path vs naive reference, same run)
# and encoder forward for the tiny and sensvla-2b grids.
add_executable(bench_lidar bench_lidar.cpp)
target_link_libraries(bench_lidar PRIVATE sensvla_bench_harness)
target_precompile_headers(bench_lidar REUSE_FROM sensvla_pch)
sensvla_warnings(bench_lidar)

find_package(benchmark QUIET)
# Each bench_*.cpp is one benchmark binary printing its figure and the
# reference it is compared against, measured in the same run.
add_executable(bench_safetensors bench_safetensors.cpp)
target_link_libraries(bench_safetensors PRIVATE sensvla_core)
target_precompile_headers(bench_safetensors REUSE_FROM sensvla_pch)
sensvla_warnings(bench_safetensors)

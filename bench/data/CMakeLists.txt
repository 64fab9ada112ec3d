# bench_data: dataset pipeline throughput (index, loader with 1 and 2
# workers, time per stage) against the bare MCAP reader in the same run.
if(NOT SENSVLA_MODEL_ONLY)
  add_executable(bench_data bench_data.cpp)
  target_link_libraries(bench_data PRIVATE sensvla_data)
  target_include_directories(bench_data PRIVATE ${CMAKE_SOURCE_DIR}/src)
  target_precompile_headers(bench_data REUSE_FROM sensvla_pch)
  sensvla_warnings(bench_data)
endif()

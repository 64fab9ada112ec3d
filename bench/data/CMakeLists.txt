# bench_data: dataset pipeline throughput (index, loader with 1 and 2
# workers for both models, with and without the chunk cache, time per
# stage) against the bare MCAP reader and against a few real tiny training
# steps of each model, all in the same run.
if(NOT SENSVLA_MODEL_ONLY)
  add_executable(bench_data bench_data.cpp train_consumption.cpp)
  target_link_libraries(bench_data PRIVATE sensvla_data sensvla_sim sensvla_train sensvla_lidar sensvla_vlm sensvla_bench_harness)
  target_include_directories(bench_data PRIVATE ${CMAKE_SOURCE_DIR}/src)
  target_precompile_headers(bench_data REUSE_FROM sensvla_pch)
  sensvla_warnings(bench_data)
endif()

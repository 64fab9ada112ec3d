# Training throughput with and without frozen-encoder caching (tiny, demo-preset data).
if(TARGET sensvla_train AND TARGET sensvla_sim)
  add_executable(bench_train bench_train.cpp)
  target_link_libraries(bench_train PRIVATE sensvla_train sensvla_sim)
  target_precompile_headers(bench_train REUSE_FROM sensvla_pch)
  sensvla_warnings(bench_train)
endif()

# bench_mcap: MCAP read/write throughput against @mcap/core in node.
if(NOT SENSVLA_MODEL_ONLY)
  add_executable(bench_mcap bench_mcap.cpp)
  target_link_libraries(bench_mcap PRIVATE sensvla_io)
  target_include_directories(bench_mcap PRIVATE ${CMAKE_SOURCE_DIR}/src)
  sensvla_warnings(bench_mcap)
endif()

# bench_dds: loopback one-way latency per message size class (UDPv4 and
# shared memory, against a bare kernel UDP datagram) and `bridge --mcap`
# throughput against the recording's real-time rate (docs/dds.md).
if(TARGET sensvla_dds)
  add_executable(bench_dds bench_dds.cpp)
  target_link_libraries(bench_dds PRIVATE sensvla_dds Threads::Threads)
  target_include_directories(bench_dds PRIVATE ${CMAKE_SOURCE_DIR}/src)
  sensvla_warnings(bench_dds)
endif()

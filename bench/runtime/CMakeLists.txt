# bench_runtime: per-tick overhead of the runtime without the model (executor,
# watchdog, limits, status, message summaries), p50/p99 on one pinned core.
add_executable(bench_runtime bench_runtime.cpp)
target_link_libraries(bench_runtime PRIVATE sensvla_runtime)
target_include_directories(bench_runtime PRIVATE ${CMAKE_SOURCE_DIR}/src)
sensvla_warnings(bench_runtime)

# bench_closed_loop: `sensvla drive`'s speed (simulated seconds per wall
# second) with the expert and with a tiny checkpoint, against the plain
# simulator in the same run, and the runtime's per-tick CPU cost inside the
# loop (message summaries, live recording, watchdog, executor, command).
add_executable(bench_closed_loop bench_closed_loop.cpp)
target_link_libraries(bench_closed_loop PRIVATE sensvla_closed_loop sensvla_policy sensvla_lidar sensvla_vlm)
target_include_directories(bench_closed_loop PRIVATE ${CMAKE_SOURCE_DIR}/src)
target_precompile_headers(bench_closed_loop REUSE_FROM sensvla_pch)
sensvla_warnings(bench_closed_loop)

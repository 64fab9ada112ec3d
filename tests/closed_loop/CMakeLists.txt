# Closed loop (docs/closed_loop.md): metrics on hand-made traces, fault
# injection and message summaries on real encoded messages (fast, unit), and
# the harness itself: episodes in the simulator with the expert, zero and a
# tiny checkpoint, determinism, faults and the `sensvla drive` command.
sensvla_test(test_closed_loop_units SOURCES test_metrics.cpp test_fault_injector.cpp
             DEPS sensvla_closed_loop LABELS unit)
sensvla_test(test_closed_loop_harness SOURCES test_drive.cpp DEPS sensvla_closed_loop LABELS unit)
sensvla_test(test_closed_loop_model TORCH SOURCES test_drive_model.cpp
             DEPS sensvla_closed_loop sensvla_policy sensvla_lidar sensvla_vlm LABELS unit)
# `sensvla serve` + `sensvla bridge --simulate` as two processes over the
# loopback wire: a loading cycle with the operator's command through the
# node, a killed and restarted bridge (about 40 s + 30 s of wall time).
if(TARGET sensvla_dds)
  sensvla_test(test_serve SOURCES test_serve.cpp DEPS sensvla_closed_loop LABELS slow)
  target_include_directories(test_serve PRIVATE ${CMAKE_SOURCE_DIR}/tests)
  # A tiny random checkpoint served live (deadline misses asserted only on an idle machine).
  sensvla_test(test_serve_model TORCH SOURCES test_serve_model.cpp
               DEPS sensvla_closed_loop sensvla_policy sensvla_lidar sensvla_vlm LABELS slow)
  target_include_directories(test_serve_model PRIVATE ${CMAKE_SOURCE_DIR}/tests)
  if(TARGET sensvla)
    add_dependencies(test_serve sensvla)
    add_dependencies(test_serve_model sensvla)
  endif()
endif()

# Trainer tests (unit: each runs in well under a second).
sensvla_test(test_train_parts TORCH SOURCES test_train_parts.cpp DEPS sensvla_train LABELS unit)
# Two processes of dist_worker form a real Gloo group over loopback.
add_executable(train_dist_worker dist_worker.cpp)
target_link_libraries(train_dist_worker PRIVATE sensvla_train)
target_precompile_headers(train_dist_worker REUSE_FROM sensvla_pch)
sensvla_warnings(train_dist_worker)
sensvla_test(test_distributed TORCH SOURCES test_distributed.cpp DEPS sensvla_train LABELS unit)
add_dependencies(test_distributed train_dist_worker)
# The loop end to end on hand-built recordings (tests/data fixtures) and a tiny random VLM.
if(TARGET sensvla_data_fixtures AND TARGET sensvla_policy)
  sensvla_test(test_trainer TORCH SOURCES test_trainer.cpp
    DEPS sensvla_train sensvla_data_fixtures LABELS unit TIMEOUT 900)
  target_include_directories(test_trainer PRIVATE ${CMAKE_SOURCE_DIR}/tests/data ${CMAKE_SOURCE_DIR}/tests/policy)
endif()
# `sensvla train` as a process: SIGKILL + --resume, and scripts/train-ddp.sh with two ranks (~15 s).
if(TARGET sensvla_data_fixtures AND TARGET sensvla_policy AND TARGET sensvla)
  sensvla_test(test_train_cli TORCH SOURCES test_train_cli.cpp
    DEPS sensvla_train sensvla_data_fixtures LABELS unit TIMEOUT 600)
  target_include_directories(test_train_cli PRIVATE ${CMAKE_SOURCE_DIR}/tests/data ${CMAKE_SOURCE_DIR}/tests/policy)
  add_dependencies(test_train_cli sensvla)
endif()

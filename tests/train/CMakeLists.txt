# Trainer tests (unit: each runs in well under a second).
sensvla_test(test_train_parts TORCH SOURCES test_train_parts.cpp DEPS sensvla_train LABELS unit)
# Two processes of dist_worker form a real Gloo group over loopback.
add_executable(train_dist_worker dist_worker.cpp)
target_link_libraries(train_dist_worker PRIVATE sensvla_train)
target_precompile_headers(train_dist_worker REUSE_FROM sensvla_pch)
sensvla_warnings(train_dist_worker)
sensvla_test(test_distributed TORCH SOURCES test_distributed.cpp DEPS sensvla_train LABELS unit)
add_dependencies(test_distributed train_dist_worker)

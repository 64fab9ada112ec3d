# Trainer tests (unit: each runs in well under a second).
sensvla_test(test_train_parts TORCH SOURCES test_train_parts.cpp DEPS sensvla_train LABELS unit)

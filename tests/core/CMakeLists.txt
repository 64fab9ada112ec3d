sensvla_test(test_core_base SOURCES test_sha256.cpp test_config.cpp test_progress.cpp test_atomic_file.cpp test_log_timer.cpp
  test_norm_stats.cpp
  DEPS sensvla_core)
sensvla_test(test_core_torch TORCH SOURCES test_safetensors.cpp test_compat.cpp DEPS sensvla_core)
# Parity with the Python safetensors library of the pinned environment
# (scripts/reference/safetensors_ref.py); skips itself without it.
sensvla_test(test_safetensors_interop TORCH SOURCES test_safetensors_interop.cpp DEPS sensvla_core LABELS interop)

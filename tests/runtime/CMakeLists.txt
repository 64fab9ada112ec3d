# Runtime core (docs/runtime.md): fault specs, stream health and modes,
# executors, latency estimate, limits, the control tick. Torch-free and
# fast (no LibTorch on the link line: each test process starts in
# milliseconds). The limits' defaults are checked against the simulator's
# MachineParams, a header-only struct of sim/machine.h (no sim function is
# called, so sensvla_sim, which brings LibTorch through sensvla_core, is
# not linked). The allocation test replaces the global operator new, so it
# gets its own executable.
sensvla_test(test_runtime
  SOURCES test_clock.cpp test_faults.cpp test_watchdog.cpp test_executor.cpp test_latency_limits.cpp
          test_controller.cpp
  DEPS sensvla_runtime Threads::Threads
  LABELS unit)
sensvla_test(test_runtime_alloc SOURCES test_runtime_alloc.cpp DEPS sensvla_runtime LABELS unit)

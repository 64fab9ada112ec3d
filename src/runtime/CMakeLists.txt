# sensvla_runtime: the torch-free core of the closed-loop runtime (SPEC §10,
# docs/runtime.md): clock, fault specs, stream health and modes, chunk
# executors, limits, latency estimate, the control tick.
#
# Torch-free at compile and link time. It uses two header-only pieces of
# other components and links none of their libraries: core/error.h (the
# project's Error, thrown directly; sensvla_core itself carries LibTorch
# onto every link line, and TorchWheel forces libtorch_cuda in with
# --no-as-needed, ~0.8 s of loading per test process) and the LoaderCommand
# struct of io/ros_messages.h (no io function is called; nlohmann_json is
# the header that file includes). core/splitmix.h is header-only too.
sensvla_library(sensvla_runtime
  SOURCES
    clock.cpp
    controller.cpp
    executor.cpp
    faults.cpp
    latency.cpp
    limits.cpp
    watchdog.cpp
  DEPS nlohmann_json::nlohmann_json)

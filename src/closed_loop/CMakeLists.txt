# sensvla_closed_loop: the runtime in a loop (SPEC §10, docs/closed_loop.md):
# sensor messages as the watchdog sees them, fault injection, chunk sources
# (a checkpoint, the scripted expert, zero), the closed-loop episode of
# `sensvla drive` over the steppable simulator, its metrics and report.
# Torch-free sources; the model source reaches LibTorch only through the
# torch-free Policy API (policy/policy.h).
sensvla_library(sensvla_closed_loop
  SOURCES
    stream_messages.cpp
    fault_injector.cpp
    chunk_source.cpp
    model_source.cpp
    metrics.cpp
    episode.cpp
    drive.cpp
    report.cpp
    serve.cpp
    sim_bridge.cpp
  DEPS sensvla_runtime sensvla_io sensvla_data sensvla_sim sensvla_policy_data sensvla_dds sensvla_viz)

# Action expert, flow matching, the sensVLA / baseline models and the Policy
# API (SPEC §4-5). Model-only: LibTorch and the model libraries, no I/O.
sensvla_library(sensvla_policy TORCH
  SOURCES
    ablation.cpp
    attention.cpp
    history.cpp
    expert.cpp
    flow.cpp
    model.cpp
    checkpoint.cpp
    policy.cpp
    benchmark.cpp
  DEPS sensvla_core sensvla_text sensvla_vlm sensvla_lidar)
sensvla_torch_free(ablation.cpp)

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
  DEPS sensvla_core sensvla_text sensvla_vlm sensvla_lidar)
sensvla_torch_free(ablation.cpp)

# From the dataset pipeline to the model: batch_input (a collated
# data::Batch as ModelInput, for the trainer and the evaluator),
# observation (a data::Sample as an Observation with the checkpoint/data
# agreement checks, for evaluation, `viz` and the runtime) and
# live_observation (the runtime's observation from a data::LiveRecording).
# Needs sensvla_data, so not in the model-only build.
if(TARGET sensvla_data)
  sensvla_library(sensvla_policy_data TORCH SOURCES batch_input.cpp live_observation.cpp observation.cpp
                  DEPS sensvla_policy sensvla_data sensvla_text)
  sensvla_torch_free(live_observation.cpp observation.cpp)
endif()

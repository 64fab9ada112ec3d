# Qwen3-VL backbone (SPEC §4.1, design/qwen3-vl.md). Builds with LibTorch and
# the header-only JSON library only, so it also builds on the GPU machine.
sensvla_library(sensvla_vlm TORCH
  SOURCES
    qwen3vl_config.cpp
    weights.cpp
    image_preprocess.cpp
    vision.cpp
    decoder.cpp
    position_ids.cpp
    lora.cpp
    state_token.cpp
    model.cpp
    random_checkpoint.cpp
  DEPS sensvla_core)
sensvla_torch_free(qwen3vl_config.cpp)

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

# `sensvla pretrain-vision` reads recordings (sensvla_io) and the dataset
# split (sensvla_data), so it joins the library only where those exist (not
# in the model-only build), as src/train adds its trainer.
if(TARGET sensvla_data)
  target_sources(sensvla_vlm PRIVATE vision_pretrain.cpp)
  target_link_libraries(sensvla_vlm PUBLIC sensvla_data sensvla_io)
endif()

# PointPillars BEV encoder and BEV tokens (SPEC §4.3, design/pointpillars.md).
# LibTorch and sensvla_core only, so it builds in the model-only configuration.
sensvla_library(sensvla_lidar TORCH
  SOURCES
    pillars.cpp
    pillars_tensor.cpp
    pillars_reference.cpp
    encoder.cpp
    encoder_io.cpp
    bev_tokens.cpp
    bev_cache.cpp
    synthetic_cloud.cpp
    bev_pretrain.cpp
  DEPS sensvla_core)

# `sensvla pretrain-bev`: batches from the dataset pipeline and the
# pretraining run. Needs sensvla_data, so not in the model-only build.
if(TARGET sensvla_data)
  sensvla_library(sensvla_lidar_pretrain TORCH
    SOURCES
      bev_pretrain_data.cpp
      bev_pretrain_run.cpp
    DEPS sensvla_lidar sensvla_data)
endif()

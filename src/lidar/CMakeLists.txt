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
    pillar_bench.cpp
    bev_pretrain.cpp
  DEPS sensvla_core)

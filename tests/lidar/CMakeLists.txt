# Lidar tests: pillariser, encoder, BEV tokens, cache. CUDA checks live in
# test_lidar_gpu (label gpu) and skip without a device.
sensvla_test(test_lidar_pillars TORCH SOURCES test_pillars.cpp DEPS sensvla_lidar LABELS unit)
sensvla_test(test_lidar_encoder TORCH SOURCES test_encoder.cpp DEPS sensvla_lidar LABELS unit)
sensvla_test(test_lidar_bev_tokens TORCH SOURCES test_bev_tokens.cpp DEPS sensvla_lidar LABELS unit)
sensvla_test(test_lidar_bev_cache TORCH SOURCES test_bev_cache.cpp DEPS sensvla_lidar LABELS unit)
sensvla_test(test_lidar_encoder_backward TORCH SOURCES test_encoder_backward.cpp DEPS sensvla_lidar LABELS unit)
sensvla_test(test_lidar_gpu TORCH SOURCES test_gpu.cpp DEPS sensvla_lidar LABELS gpu)
sensvla_test(test_lidar_bev_pretrain TORCH SOURCES test_bev_pretrain.cpp DEPS sensvla_lidar LABELS unit)
if(TARGET sensvla)
  sensvla_test(test_lidar_cli SOURCES test_lidar_cli.cpp DEPS nlohmann_json::nlohmann_json LABELS unit)
  add_dependencies(test_lidar_cli sensvla)
endif()
# BEV pretraining from the dataset pipeline (sensvla pretrain-bev).
if(TARGET sensvla_lidar_pretrain)
  sensvla_test(test_lidar_bev_labels SOURCES test_bev_labels.cpp DEPS sensvla_data sensvla_sim LABELS unit)
  sensvla_test(test_lidar_bev_pretrain_data TORCH SOURCES test_bev_pretrain_data.cpp
    DEPS sensvla_lidar_pretrain sensvla_sim LABELS unit)
endif()
if(TARGET sensvla AND TARGET sensvla_lidar_pretrain)
  sensvla_test(test_lidar_pretrain_bev_cli TORCH SOURCES test_pretrain_bev_cli.cpp
    DEPS sensvla_lidar sensvla_data_fixtures nlohmann_json::nlohmann_json LABELS unit)
  add_dependencies(test_lidar_pretrain_bev_cli sensvla)
endif()

# sensvla_train: the training recipe of SPEC §6 — optimizer with named groups,
# schedule, EMA, atomic checkpoint directories, metrics log, data-parallel
# ranks, and the loop that ties them to the dataset and the policy model.
sensvla_library(sensvla_train TORCH
  SOURCES
    adamw.cpp
    checkpoint_dir.cpp
    distributed.cpp
    ema.cpp
    lr_schedule.cpp
    metrics_log.cpp
  DEPS sensvla_core)
sensvla_torch_free(checkpoint_dir.cpp lr_schedule.cpp metrics_log.cpp)
if(TARGET sensvla_policy_data AND TARGET sensvla_viz)
  target_sources(sensvla_train PRIVATE encoder_cache.cpp trainer.cpp)
  target_link_libraries(sensvla_train PUBLIC sensvla_data sensvla_policy sensvla_policy_data sensvla_text sensvla_viz)
endif()

# sensvla_pipeline: orchestration above every other layer. The demo
# (`sensvla demo`, `make demo`) runs simulate, index, a random VLM, BEV
# pretraining, training both models, evaluation, pictures and the report,
# each through the library entry point of its own command.
if(TARGET sensvla_eval_run AND TARGET sensvla_train AND TARGET sensvla_sim AND TARGET sensvla_lidar_pretrain)
  sensvla_library(sensvla_pipeline TORCH SOURCES demo.cpp
                  DEPS sensvla_eval_run sensvla_eval sensvla_train sensvla_lidar_pretrain sensvla_sim sensvla_data sensvla_vlm
                       sensvla_closed_loop)
endif()

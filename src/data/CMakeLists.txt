# sensvla_data: recordings -> synchronised, validated samples (SPEC §3),
# the split, normalisation statistics, transforms and the batch loader;
# bev_labels/bev_samples read the simulator's BEV ground truth for pretraining.
# Only loader.{h,cpp} use torch (the collated Batch); every other header is
# torch-free. Needs the I/O library, so it is left out of the model-only build.
if(NOT SENSVLA_MODEL_ONLY)
  sensvla_library(sensvla_data TORCH
    SOURCES
      assembler.cpp
      bev_labels.cpp
      bev_samples.cpp
      dataset.cpp
      index_cache.cpp
      live_recording.cpp
      loader.cpp
      recording.cpp
      recording_builder.cpp
      sample.cpp
      split.cpp
      stats.cpp
      sync.cpp
      transforms.cpp
    DEPS sensvla_core sensvla_io Threads::Threads)
  sensvla_torch_free(assembler.cpp bev_labels.cpp bev_samples.cpp dataset.cpp index_cache.cpp live_recording.cpp
                     recording.cpp recording_builder.cpp sample.cpp split.cpp stats.cpp sync.cpp transforms.cpp)
endif()

# sensvla_train: the training recipe of SPEC §6 — optimizer with named groups,
# schedule, EMA, atomic checkpoint directories, metrics log.
sensvla_library(sensvla_train TORCH
  SOURCES
    adamw.cpp
    checkpoint_dir.cpp
    distributed.cpp
    ema.cpp
    lr_schedule.cpp
    metrics_log.cpp
  DEPS sensvla_core)

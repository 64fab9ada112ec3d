# sensvla_eval: the evaluation protocol of SPEC §7 — metrics on predicted
# chunks, the paper's tables as Markdown/CSV, model comparison.
if(NOT SENSVLA_MODEL_ONLY)
  sensvla_library(sensvla_eval SOURCES metrics.cpp report.cpp DEPS sensvla_core)
endif()

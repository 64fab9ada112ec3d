# sensvla_eval: the evaluation protocol of SPEC §7 — metrics on predicted
# chunks, the paper's tables (and the demo's report) as Markdown/CSV, model
# comparison with sequence-bootstrap intervals. Torch-free.
# sensvla_eval_run: running models over a dataset (evaluation, ablations,
# qualitative pictures); every other *.cpp here.
if(NOT SENSVLA_MODEL_ONLY)
  sensvla_library(sensvla_eval SOURCES metrics.cpp report.cpp bootstrap.cpp seeds.cpp phase.cpp diagnostics.cpp DEPS sensvla_core)
  file(GLOB SENSVLA_EVAL_RUN_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
  list(REMOVE_ITEM SENSVLA_EVAL_RUN_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/metrics.cpp ${CMAKE_CURRENT_SOURCE_DIR}/report.cpp
       ${CMAKE_CURRENT_SOURCE_DIR}/bootstrap.cpp ${CMAKE_CURRENT_SOURCE_DIR}/seeds.cpp ${CMAKE_CURRENT_SOURCE_DIR}/phase.cpp
       ${CMAKE_CURRENT_SOURCE_DIR}/diagnostics.cpp)
  if(SENSVLA_EVAL_RUN_SOURCES)
    sensvla_library(sensvla_eval_run TORCH SOURCES ${SENSVLA_EVAL_RUN_SOURCES}
                    DEPS sensvla_eval sensvla_policy sensvla_policy_data sensvla_data sensvla_viz)
    sensvla_torch_free(qualitative.cpp)
  endif()
endif()

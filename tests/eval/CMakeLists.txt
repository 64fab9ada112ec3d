if(TARGET sensvla_eval)
  sensvla_test(test_eval_metrics SOURCES test_metrics.cpp DEPS sensvla_eval LABELS unit)
  sensvla_test(test_eval_bootstrap SOURCES test_bootstrap.cpp DEPS sensvla_eval LABELS unit)
  sensvla_test(test_eval_diagnostics_report SOURCES test_diagnostics_report.cpp DEPS sensvla_eval LABELS unit)
endif()
# Phase groups from prompts against simulator sessions; the phase split of the metrics.
if(TARGET sensvla_eval AND TARGET sensvla_sim)
  sensvla_test(test_eval_phase SOURCES test_phase.cpp DEPS sensvla_eval sensvla_sim LABELS unit)
endif()
if(TARGET sensvla_eval AND TARGET sensvla)
  sensvla_test(test_compare_cli SOURCES test_compare_cli.cpp DEPS sensvla_eval LABELS unit)
  add_dependencies(test_compare_cli sensvla)
endif()
# The evaluation run end to end on hand-built recordings with tiny random checkpoints.
if(TARGET sensvla_eval_run AND TARGET sensvla_data_fixtures AND TARGET sensvla)
  sensvla_test(test_evaluator TORCH SOURCES test_evaluator.cpp
    DEPS sensvla_eval_run sensvla_data_fixtures LABELS unit TIMEOUT 600)
  target_include_directories(test_evaluator PRIVATE ${CMAKE_SOURCE_DIR}/tests/data ${CMAKE_SOURCE_DIR}/tests/policy)
  add_dependencies(test_evaluator sensvla)
endif()
# The evaluator's diagnostics (gates, BEV attention shares, per-phase errors) on tiny checkpoints.
if(TARGET sensvla_eval_run AND TARGET sensvla_data_fixtures)
  sensvla_test(test_eval_diagnostics TORCH SOURCES test_eval_diagnostics.cpp
    DEPS sensvla_eval_run sensvla_data_fixtures LABELS unit TIMEOUT 300)
  target_include_directories(test_eval_diagnostics PRIVATE ${CMAKE_SOURCE_DIR}/tests/data ${CMAKE_SOURCE_DIR}/tests/policy)
endif()
# Qualitative pictures (eval/qualitative.h): the drawing checked pixel by
# pixel on hand-made scenes; VizSession and `sensvla viz` on fixture recordings.
if(TARGET sensvla_eval_run)
  sensvla_test(test_qualitative SOURCES test_qualitative.cpp DEPS sensvla_eval_run LABELS unit)
endif()
if(TARGET sensvla_eval_run AND TARGET sensvla_data_fixtures AND TARGET sensvla)
  sensvla_test(test_viz_cli TORCH SOURCES test_viz_cli.cpp DEPS sensvla_eval_run sensvla_data_fixtures LABELS unit)
  target_include_directories(test_viz_cli PRIVATE ${CMAKE_SOURCE_DIR}/tests/data ${CMAKE_SOURCE_DIR}/tests/policy)
  add_dependencies(test_viz_cli sensvla)
endif()

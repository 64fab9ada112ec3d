if(TARGET sensvla_eval)
  sensvla_test(test_eval_metrics SOURCES test_metrics.cpp DEPS sensvla_eval LABELS unit)
endif()

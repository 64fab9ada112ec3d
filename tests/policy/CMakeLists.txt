# Policy tests: expert, flow matching, models, checkpoints, Policy API, guided act (tiny sizes, seconds).
sensvla_test(test_policy_expert TORCH SOURCES test_expert.cpp DEPS sensvla_policy LABELS unit)
sensvla_test(test_policy_attention_probe TORCH SOURCES test_attention_probe.cpp DEPS sensvla_policy LABELS unit)
sensvla_test(test_policy_flow TORCH SOURCES test_flow.cpp DEPS sensvla_policy LABELS unit)
sensvla_test(test_policy_model TORCH SOURCES test_model.cpp DEPS sensvla_policy LABELS unit)
sensvla_test(test_policy_api TORCH SOURCES test_policy.cpp DEPS sensvla_policy LABELS unit)
sensvla_test(test_policy_guided TORCH SOURCES test_guided.cpp DEPS sensvla_policy LABELS unit)
sensvla_test(test_policy_gpu TORCH SOURCES test_policy_gpu.cpp DEPS sensvla_policy LABELS gpu)
# The runtime's observation from live messages against the evaluator's from
# the file, on a simulated sequence (torch only through the link).
if(TARGET sensvla_policy_data AND NOT SENSVLA_MODEL_ONLY)
  sensvla_test(test_policy_live SOURCES test_live_observation.cpp DEPS sensvla_policy_data sensvla_sim LABELS unit)
endif()

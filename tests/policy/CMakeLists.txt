# Policy tests: expert, flow matching, models, checkpoints, Policy API (tiny sizes, seconds).
sensvla_test(test_policy_expert TORCH SOURCES test_expert.cpp DEPS sensvla_policy LABELS unit)
sensvla_test(test_policy_flow TORCH SOURCES test_flow.cpp DEPS sensvla_policy LABELS unit)
sensvla_test(test_policy_model TORCH SOURCES test_model.cpp DEPS sensvla_policy LABELS unit)
sensvla_test(test_policy_api TORCH SOURCES test_policy.cpp DEPS sensvla_policy LABELS unit)
sensvla_test(test_policy_gpu TORCH SOURCES test_policy_gpu.cpp DEPS sensvla_policy LABELS gpu)

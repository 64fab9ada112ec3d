# Qwen3-VL backbone tests on tiny random checkpoints (whole suite: seconds).
sensvla_test(test_vlm_parts TORCH SOURCES test_vlm_parts.cpp DEPS sensvla_vlm LABELS unit)
sensvla_test(test_vlm_model TORCH SOURCES test_vlm_model.cpp DEPS sensvla_vlm LABELS unit)
if(TARGET sensvla)
  sensvla_test(test_vlm_cli SOURCES test_vlm_cli.cpp DEPS nlohmann_json::nlohmann_json LABELS unit)
  add_dependencies(test_vlm_cli sensvla)
endif()
# LoRA adapter files against Hugging Face peft (reference Python; skips without it).
sensvla_test(test_peft_interop TORCH SOURCES test_peft_interop.cpp DEPS sensvla_vlm LABELS interop)

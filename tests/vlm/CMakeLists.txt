# Qwen3-VL backbone tests on tiny random checkpoints (whole suite: seconds).
sensvla_test(test_vlm_parts TORCH SOURCES test_vlm_parts.cpp DEPS sensvla_vlm LABELS unit)
sensvla_test(test_vlm_model TORCH SOURCES test_vlm_model.cpp DEPS sensvla_vlm LABELS unit)
if(TARGET sensvla)
  sensvla_test(test_vlm_cli SOURCES test_vlm_cli.cpp DEPS nlohmann_json::nlohmann_json LABELS unit)
  add_dependencies(test_vlm_cli sensvla)
  target_link_libraries(test_vlm_cli PRIVATE sensvla_io)  # test pictures for `vlm forward`
  sensvla_test(test_pretrain_vision_cli TORCH SOURCES test_pretrain_vision_cli.cpp
    DEPS sensvla_vlm nlohmann_json::nlohmann_json LABELS unit)
  add_dependencies(test_pretrain_vision_cli sensvla)
endif()
# LoRA adapter files against Hugging Face peft (reference Python; skips without it).
sensvla_test(test_peft_interop TORCH SOURCES test_peft_interop.cpp DEPS sensvla_vlm LABELS interop)
# Parity with Hugging Face transformers (the pinned Python environment; skips
# without it): checkpoints made by transformers, run by `sensvla vlm forward`.
# The tiny config takes about a minute; the 2B widths about two (slow).
if(TARGET sensvla)
  sensvla_test(test_vlm_hf_parity TORCH SOURCES test_vlm_hf_parity.cpp
    DEPS sensvla_vlm sensvla_io sensvla_text nlohmann_json::nlohmann_json LABELS interop)
  add_dependencies(test_vlm_hf_parity sensvla)
  sensvla_test(test_vlm_hf_parity_2b TORCH SOURCES test_vlm_hf_parity_2b.cpp
    DEPS sensvla_vlm sensvla_io nlohmann_json::nlohmann_json LABELS interop slow)
  add_dependencies(test_vlm_hf_parity_2b sensvla)
endif()

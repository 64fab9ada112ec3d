# `sensvla demo --scale smoke`: every stage of the main job (a few minutes on 2 cores).
if(TARGET sensvla_pipeline AND TARGET sensvla)
  sensvla_test(test_demo_cli SOURCES test_demo_cli.cpp DEPS sensvla_eval LABELS slow TIMEOUT 1500)
  add_dependencies(test_demo_cli sensvla)
endif()

if(TARGET sensvla_viz)
  sensvla_test(test_viz SOURCES test_viz.cpp DEPS sensvla_viz LABELS unit)
endif()

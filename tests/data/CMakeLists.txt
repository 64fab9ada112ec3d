# Tests of sensvla_data on hand-built MCAP fixtures (data_test_util.h).
# tokenizer_corpus.jsonl / tokenizer_golden.jsonl in this folder belong to the
# tokenizer tests (tests/text).
if(NOT SENSVLA_MODEL_ONLY)
  add_library(sensvla_data_fixtures STATIC data_test_util.cpp)
  target_link_libraries(sensvla_data_fixtures PUBLIC sensvla_io)
  target_include_directories(sensvla_data_fixtures PUBLIC ${CMAKE_SOURCE_DIR}/src ${CMAKE_SOURCE_DIR}/tests)
  sensvla_warnings(sensvla_data_fixtures)
  sensvla_test(test_data SOURCES test_sync.cpp test_assembly.cpp test_pipeline.cpp
    DEPS sensvla_data sensvla_data_fixtures LABELS unit)
  # Live recordings against the file path on a simulated sequence.
  sensvla_test(test_data_live SOURCES test_live_recording.cpp DEPS sensvla_data sensvla_data_fixtures sensvla_sim
    LABELS unit)
  sensvla_test(test_data_loader TORCH SOURCES test_loader.cpp DEPS sensvla_data sensvla_data_fixtures LABELS unit)
  # Runs the sensvla binary.
  sensvla_test(test_data_cli SOURCES test_index_cli.cpp DEPS sensvla_data sensvla_data_fixtures LABELS unit)
  if(TARGET sensvla)
    add_dependencies(test_data_cli sensvla)
  endif()
endif()

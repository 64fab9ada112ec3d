find_package(CLI11 REQUIRED)
# `sensvla bench policy|pillars` run the harness of bench/harness, which is
# built with the CLI even when the benchmarks themselves are not
# (SENSVLA_BUILD_BENCH=OFF).
if(NOT TARGET sensvla_bench_harness)
  add_subdirectory(${CMAKE_SOURCE_DIR}/bench/harness ${CMAKE_BINARY_DIR}/bench/harness)
endif()
# Each cmd_*.cpp registers one subcommand; a new command only adds its file.
file(GLOB SENSVLA_COMMANDS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cpp)
add_executable(sensvla main.cpp ${SENSVLA_COMMANDS})
target_include_directories(sensvla PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
# Link every component library that exists.
foreach(lib sensvla_core sensvla_text sensvla_io sensvla_viz sensvla_sim sensvla_data sensvla_vlm sensvla_lidar
            sensvla_lidar_pretrain sensvla_policy sensvla_policy_data sensvla_train sensvla_eval sensvla_eval_run sensvla_pipeline
            sensvla_runtime sensvla_dds sensvla_closed_loop sensvla_bench_harness)
  if(TARGET ${lib})
    target_link_libraries(sensvla PRIVATE ${lib})
  endif()
endforeach()
target_link_libraries(sensvla PRIVATE CLI11::CLI11)
target_precompile_headers(sensvla REUSE_FROM sensvla_pch)
sensvla_warnings(sensvla)
# Commands that never include torch compile without the torch PCH (seconds, not ~10 s).
sensvla_torch_free(cmd_bench.cpp cmd_bench_policy.cpp cmd_compare.cpp cmd_demo.cpp cmd_eval.cpp cmd_index.cpp
                   cmd_inspect.cpp cmd_pretrain_bev.cpp cmd_simulate.cpp cmd_tokenize.cpp cmd_train.cpp cmd_viz.cpp
                   cmd_bridge.cpp cmd_record.cpp cmd_serve.cpp)

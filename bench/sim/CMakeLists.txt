# bench_sim: simulated seconds per wall second (demo and paper presets) with the stage split.
if(NOT SENSVLA_MODEL_ONLY)
  add_executable(bench_sim bench_sim.cpp)
  target_link_libraries(bench_sim PRIVATE sensvla_sim)
  target_include_directories(bench_sim PRIVATE ${CMAKE_SOURCE_DIR}/src)
  sensvla_warnings(bench_sim)
endif()

# Benchmarks: one folder per component (bench/<component>/CMakeLists.txt).
# Each binary prints its figure and the reference it is compared against,
# measured in the same run; scripts/bench.sh runs them all (`make bench`).
# The harness library behind `sensvla bench` comes first (the CLI's
# CMakeLists adds it in full builds, this file in model-only ones).
if(NOT TARGET sensvla_bench_harness)
  add_subdirectory(harness)
endif()
foreach(component ${SENSVLA_COMPONENTS})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${component}/CMakeLists.txt)
    add_subdirectory(${component})
  endif()
endforeach()

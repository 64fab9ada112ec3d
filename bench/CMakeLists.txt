# Benchmarks: one folder per component (bench/<component>/CMakeLists.txt).
# Each binary prints its figure and the reference it is compared against,
# measured in the same run; scripts/bench.sh runs them all (`make bench`).
foreach(component ${SENSVLA_COMPONENTS})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${component}/CMakeLists.txt)
    add_subdirectory(${component})
  endif()
endforeach()

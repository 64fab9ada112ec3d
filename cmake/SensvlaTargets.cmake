# Helpers that give every project target the same shape: include root at src/,
# warnings as errors, the shared torch PCH for targets that use torch.

function(sensvla_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra)
  if(SENSVLA_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# sensvla_library(name [TORCH] SOURCES a.cpp ... [DEPS lib ...])
# A static library for one component folder. TORCH links LibTorch and reuses
# the precompiled torch header; without it the library stays torch-free.
function(sensvla_library name)
  cmake_parse_arguments(ARG "TORCH" "" "SOURCES;DEPS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  target_include_directories(${name} PUBLIC ${CMAKE_SOURCE_DIR}/src)
  target_link_libraries(${name} PUBLIC ${ARG_DEPS})
  if(ARG_TORCH)
    target_link_libraries(${name} PUBLIC torch)
    target_precompile_headers(${name} REUSE_FROM sensvla_pch)
  endif()
  sensvla_warnings(${name})
endfunction()

# sensvla_torch_free(a.cpp ...)
# Sources of a TORCH target that include no torch header, directly or through
# project headers: they compile without the torch PCH, whose ~700 MB image
# costs each translation unit ~10 s to load on the dev VM. Call it in the
# directory that defines the target. `python3 scripts/pch_audit.py build`
# lists the sources to add or remove.
function(sensvla_torch_free)
  set_source_files_properties(${ARGN} PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
endfunction()

# sensvla_test(name [TORCH] SOURCES ... DEPS ... [LABELS unit ...])
# A GoogleTest executable; every TEST becomes one ctest entry with the labels.
# Compiled with SENSVLA_TEST_OPTIONS (-Og in optimised builds, CMakeLists.txt).
function(sensvla_test name)
  cmake_parse_arguments(ARG "TORCH" "TIMEOUT" "SOURCES;DEPS;LABELS" ${ARGN})
  if(NOT ARG_LABELS)
    set(ARG_LABELS unit)
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 600)
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} sensvla_build_paths GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR}/src ${CMAKE_SOURCE_DIR}/tests)
  target_compile_options(${name} PRIVATE ${SENSVLA_TEST_OPTIONS})
  if(ARG_TORCH)
    target_precompile_headers(${name} REUSE_FROM ${SENSVLA_TEST_PCH})
  endif()
  sensvla_warnings(${name})
  gtest_discover_tests(${name}
    PROPERTIES LABELS "${ARG_LABELS}" TIMEOUT ${ARG_TIMEOUT}
    DISCOVERY_TIMEOUT 120)
endfunction()

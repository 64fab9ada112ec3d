# libFuzzer targets need clang; the main build may use g++. Build them in a
# clang sub-build (small: no torch) when clang++ is available.
find_program(SENSVLA_CLANGXX NAMES clang++ clang++-14)
if(SENSVLA_CLANGXX)
  include(ExternalProject)
  ExternalProject_Add(sensvla_fuzzers
    SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/targets
    BINARY_DIR ${CMAKE_BINARY_DIR}/fuzz
    CMAKE_ARGS -DCMAKE_CXX_COMPILER=${SENSVLA_CLANGXX} -DCMAKE_BUILD_TYPE=RelWithDebInfo
               -DSENSVLA_SOURCE_DIR=${CMAKE_SOURCE_DIR} -G Ninja
    BUILD_ALWAYS ON
    INSTALL_COMMAND ""
    USES_TERMINAL_BUILD OFF)
  if(SENSVLA_BUILD_TESTS)
    # Bounded fuzzing runs, each seeded from its corpus directory.
    file(GLOB SENSVLA_FUZZ_TARGETS RELATIVE ${CMAKE_CURRENT_SOURCE_DIR}/targets
         ${CMAKE_CURRENT_SOURCE_DIR}/targets/fuzz_*.cpp)
    foreach(src ${SENSVLA_FUZZ_TARGETS})
      get_filename_component(name ${src} NAME_WE)
      add_test(NAME ${name}
        COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzzer.sh ${CMAKE_BINARY_DIR}/fuzz/${name}
                ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name} 60)
      set_tests_properties(${name} PROPERTIES LABELS slow TIMEOUT 300)
    endforeach()
  endif()
endif()

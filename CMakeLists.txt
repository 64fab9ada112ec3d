# sensVLA — top-level build.
#
# One static library per component folder under src/, one `sensvla` binary,
# tests under tests/ (ctest labels unit, slow, interop, gpu), benchmarks under
# bench/. Build against another LibTorch with -DCMAKE_PREFIX_PATH=<torch cmake dir>.
cmake_minimum_required(VERSION 3.18)
project(sensvla VERSION 0.1.0 LANGUAGES CXX C)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(SENSVLA_ASAN "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(SENSVLA_WERROR "Treat warnings in project code as errors" ON)
option(SENSVLA_BUILD_TESTS "Build tests" ON)
option(SENSVLA_BUILD_BENCH "Build benchmarks" ON)
option(SENSVLA_BUILD_FUZZ "Build libFuzzer targets with clang (sub-build)" ON)
option(SENSVLA_SIM_PGO "Build the simulator library with a profile from a short training run (GCC)" ON)
# The GPU machine carries LibTorch but none of the Debian I/O libraries; the
# tokenizer (text) comes along for the Policy API, its pcre2/utf8proc unpacked
# by scripts/device/fetch-deps.sh;
# model targets (core, vlm, lidar, policy, bench) must build without them.
option(SENSVLA_MODEL_ONLY "Build only the model targets (no I/O libraries)" OFF)
# The Python package's extension module (src/python). Its build needs
# position-independent libraries, so the main build makes it in a sub-build
# (cmake/PythonPackage.cmake, build/python) and `pip install .` in build/wheel (pyproject.toml).
option(SENSVLA_PYTHON_MODULE "Build the Python extension module sensvla._native" OFF)

# Global so that every target compiles with identical flags and can share the
# PCH. No absolute path goes here (core/build_paths.h holds them), so that a
# second clone of the same commit compiles from the ccache.
add_compile_definitions(SENSVLA_VERSION="${PROJECT_VERSION}")

list(APPEND CMAKE_MODULE_PATH ${CMAKE_SOURCE_DIR}/cmake)
include(SensvlaTargets)
include(Ccache)

# LibTorch: by default the one of the pinned Python environment's torch wheel
# (SENSVLA_PYTHON, set by the Makefile from scripts/setup.sh's environment),
# described by cmake/TorchWheel.cmake because the wheel's own config needs a
# CUDA toolkit. With SENSVLA_PYTHON empty, find_package(Torch) finds another
# LibTorch through CMAKE_PREFIX_PATH (e.g. a GPU machine's, whose CUDA
# toolkit the wheel's config then uses).
set(SENSVLA_PYTHON "" CACHE FILEPATH "Python whose torch wheel provides LibTorch")
# `pip install .` (scikit-build-core): the interpreter that builds the package.
if(NOT SENSVLA_PYTHON AND SKBUILD)
  set(SENSVLA_PYTHON "${Python3_EXECUTABLE}" CACHE FILEPATH "Python whose torch wheel provides LibTorch" FORCE)
endif()
if(SENSVLA_PYTHON)
  include(TorchWheel)
  sensvla_torch_from_wheel(${SENSVLA_PYTHON})
else()
  find_package(Torch REQUIRED)
  set(SENSVLA_TORCH_CUDA ${CAFFE2_USE_CUDA})
endif()
find_package(Threads REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
message(STATUS "LibTorch ${Torch_VERSION} from ${Torch_DIR}, CUDA compiled in: ${SENSVLA_TORCH_CUDA}")

if(SENSVLA_ASAN)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer
                      -fno-sanitize=vptr)
  add_link_options(-fsanitize=address,undefined)
endif()

# Precompiled torch header shared by every translation unit that needs torch.
add_library(sensvla_pch OBJECT cmake/pch_anchor.cpp)
target_link_libraries(sensvla_pch PUBLIC torch)
target_precompile_headers(sensvla_pch PUBLIC src/core/pch.h)
sensvla_warnings(sensvla_pch)

# Test executables compile at -Og in optimised builds: their code is test
# bodies and naive references, and -O2 makes a torch test's translation unit
# ~1.5x as slow to compile (26 s against 17 s on the dev VM). The libraries
# they test keep the build type's flags. The optimisation level must match the
# PCH's, so the tests get their own.
set(SENSVLA_TEST_PCH sensvla_pch)
if(SENSVLA_BUILD_TESTS AND CMAKE_BUILD_TYPE MATCHES "^(RelWithDebInfo|Release)$" AND NOT SENSVLA_ASAN)
  set(SENSVLA_TEST_OPTIONS -Og)
  set(SENSVLA_TEST_PCH sensvla_pch_tests)
  add_library(sensvla_pch_tests OBJECT cmake/pch_anchor.cpp)
  target_link_libraries(sensvla_pch_tests PUBLIC torch)
  target_compile_options(sensvla_pch_tests PRIVATE ${SENSVLA_TEST_OPTIONS})
  target_precompile_headers(sensvla_pch_tests PUBLIC src/core/pch.h)
  sensvla_warnings(sensvla_pch_tests)
endif()

# Components in dependency order. A model-only build keeps the targets that
# need nothing beyond LibTorch and header-only libraries.
if(SENSVLA_MODEL_ONLY)
  set(SENSVLA_COMPONENTS core text vlm lidar policy)
else()
  set(SENSVLA_COMPONENTS core text io viz sim data vlm lidar policy train eval pipeline runtime dds closed_loop)
endif()
foreach(component ${SENSVLA_COMPONENTS})
  if(EXISTS ${CMAKE_SOURCE_DIR}/src/${component}/CMakeLists.txt)
    add_subdirectory(src/${component})
  endif()
endforeach()

if(NOT SENSVLA_MODEL_ONLY)
  add_subdirectory(apps/sensvla)
endif()

if(SENSVLA_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SENSVLA_PYTHON_MODULE)
  add_subdirectory(src/python)
elseif(SENSVLA_PYTHON AND NOT SENSVLA_MODEL_ONLY AND NOT SENSVLA_ASAN)
  # (Not under ASan: an instrumented module would need libasan preloaded into Python.)
  include(PythonPackage)
endif()
if(SENSVLA_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(SENSVLA_BUILD_FUZZ AND NOT SENSVLA_MODEL_ONLY)
  add_subdirectory(fuzz)
endif()

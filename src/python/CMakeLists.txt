# sensvla._native: the Python extension module of the `sensvla` package
# (python/sensvla/). Built only with SENSVLA_PYTHON_MODULE, in a build whose
# libraries are position-independent: build/python, the sub-build that
# cmake/PythonPackage.cmake adds to the main build, or scikit-build-core's
# build/wheel/ for `pip install .`. It uses the pybind11 that ships inside the
# torch wheel and links libtorch_python, so torch.Tensor crosses the boundary
# through torch's own casters (no copy) and one LibTorch is loaded: the one
# `import torch` loaded first (python/sensvla/__init__.py imports it before
# this module; no RUNPATH to a particular wheel is baked in).
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)
set(SENSVLA_TORCH_LIB "${TORCH_INSTALL_PREFIX}/lib")

Python3_add_library(sensvla_native MODULE WITH_SOABI
  module.cpp
  errors.cpp
  policy_bindings.cpp
  data_bindings.cpp
  io_bindings.cpp
  sim_bindings.cpp
  env_bindings.cpp
  testing.cpp)
set_target_properties(sensvla_native PROPERTIES
  OUTPUT_NAME _native
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python/sensvla
  CXX_VISIBILITY_PRESET hidden
  BUILD_RPATH ""
  SKIP_BUILD_RPATH ON
  INSTALL_RPATH "")
target_include_directories(sensvla_native PRIVATE ${CMAKE_SOURCE_DIR}/src)
target_compile_definitions(sensvla_native PRIVATE TORCH_EXTENSION_NAME=_native)
target_link_libraries(sensvla_native PRIVATE
  sensvla_policy_data sensvla_policy sensvla_data sensvla_sim sensvla_io sensvla_lidar sensvla_vlm
  sensvla_text sensvla_core sensvla_build_paths
  torch ${SENSVLA_TORCH_LIB}/libtorch_python.so)
target_precompile_headers(sensvla_native REUSE_FROM sensvla_pch)
sensvla_warnings(sensvla_native)
# Only PyInit__native is exported: the static libraries' symbols stay inside.
target_link_options(sensvla_native PRIVATE
  -Wl,--version-script=${CMAKE_CURRENT_SOURCE_DIR}/exports.map)
install(TARGETS sensvla_native LIBRARY DESTINATION sensvla)

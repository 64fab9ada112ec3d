find_package(tomlplusplus REQUIRED)
sensvla_library(sensvla_core TORCH
  SOURCES
    atomic_file.cpp
    config.cpp
    device.cpp
    error.cpp
    format.cpp
    log.cpp
    mapped_file.cpp
    norm_stats.cpp
    progress.cpp
    safetensors.cpp
    safetensors_header.cpp
    sha256.cpp
  DEPS nlohmann_json::nlohmann_json Threads::Threads)
# Only safetensors.cpp uses torch.
sensvla_torch_free(atomic_file.cpp config.cpp error.cpp format.cpp log.cpp mapped_file.cpp norm_stats.cpp
                   progress.cpp safetensors_header.cpp sha256.cpp)
if(TARGET tomlplusplus::tomlplusplus)
  target_link_libraries(sensvla_core PUBLIC tomlplusplus::tomlplusplus)
endif()
# The build's absolute paths, in this one torch-free translation unit only
# (core/build_paths.h); tests and benchmarks link it through sensvla_core or
# directly.
sensvla_library(sensvla_build_paths SOURCES build_paths.cpp)
target_compile_definitions(sensvla_build_paths PRIVATE
  SENSVLA_BUILD_SOURCE_DIR="${CMAKE_SOURCE_DIR}" SENSVLA_BUILD_BINARY_DIR="${CMAKE_BINARY_DIR}"
  SENSVLA_BUILD_PYTHON="${SENSVLA_PYTHON}")
target_link_libraries(sensvla_core PUBLIC sensvla_build_paths)

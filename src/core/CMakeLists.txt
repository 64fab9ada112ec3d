find_package(tomlplusplus REQUIRED)
sensvla_library(sensvla_core TORCH
  SOURCES
    atomic_file.cpp
    config.cpp
    error.cpp
    log.cpp
    mapped_file.cpp
    norm_stats.cpp
    progress.cpp
    safetensors.cpp
    safetensors_header.cpp
    sha256.cpp
  DEPS nlohmann_json::nlohmann_json Threads::Threads)
# Only safetensors.cpp uses torch.
sensvla_torch_free(atomic_file.cpp config.cpp error.cpp log.cpp mapped_file.cpp norm_stats.cpp
                   progress.cpp safetensors_header.cpp sha256.cpp)
if(TARGET tomlplusplus::tomlplusplus)
  target_link_libraries(sensvla_core PUBLIC tomlplusplus::tomlplusplus)
endif()

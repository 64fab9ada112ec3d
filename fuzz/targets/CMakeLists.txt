# Clang sub-build for libFuzzer targets: each fuzz_*.cpp links the torch-free
# sources it exercises, compiled with ASan + UBSan + coverage.
cmake_minimum_required(VERSION 3.18)
project(sensvla_fuzz LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(nlohmann_json 3 REQUIRED)
set(SRC ${SENSVLA_SOURCE_DIR}/src)
add_compile_options(-fsanitize=fuzzer,address,undefined -fno-omit-frame-pointer -g)
add_link_options(-fsanitize=fuzzer,address,undefined)

add_executable(fuzz_safetensors_header fuzz_safetensors_header.cpp
  ${SRC}/core/safetensors_header.cpp ${SRC}/core/error.cpp)
target_include_directories(fuzz_safetensors_header PRIVATE ${SRC})
target_link_libraries(fuzz_safetensors_header PRIVATE nlohmann_json::nlohmann_json)

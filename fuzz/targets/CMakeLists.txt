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

# MCAP reader and CDR decoders (sensvla_io sources, linked directly).
find_package(zstd REQUIRED)
find_package(fastcdr REQUIRED)
find_library(SENSVLA_FUZZ_LZ4 NAMES lz4 REQUIRED)
find_package(ZLIB REQUIRED)
find_path(SENSVLA_FUZZ_ISAL_INCLUDE isa-l/crc.h REQUIRED)
find_library(SENSVLA_FUZZ_ISAL NAMES isal REQUIRED)
set(SENSVLA_IO_FUZZ_SOURCES
  ${SRC}/io/cdr.cpp ${SRC}/io/chunk_cache.cpp ${SRC}/io/compression.cpp ${SRC}/io/crc32.cpp ${SRC}/io/mcap_reader.cpp
  ${SRC}/io/mcap_records.cpp ${SRC}/io/mcap_writer.cpp ${SRC}/io/msg_definitions.cpp
  ${SRC}/io/ros_messages.cpp ${SRC}/io/pointcloud.cpp ${SRC}/io/sources.cpp
  ${SRC}/core/error.cpp ${SRC}/core/mapped_file.cpp ${SRC}/core/atomic_file.cpp)
# Compiled once, shared by both targets.
add_library(sensvla_io_fuzz OBJECT ${SENSVLA_IO_FUZZ_SOURCES})
target_include_directories(sensvla_io_fuzz PUBLIC ${SRC} ${SENSVLA_FUZZ_ISAL_INCLUDE})
target_compile_definitions(sensvla_io_fuzz PUBLIC SENSVLA_VERSION="fuzz")
target_link_libraries(sensvla_io_fuzz PUBLIC nlohmann_json::nlohmann_json zstd::libzstd_shared fastcdr ZLIB::ZLIB
                      ${SENSVLA_FUZZ_LZ4} ${SENSVLA_FUZZ_ISAL})
foreach(target fuzz_mcap_records fuzz_cdr)
  add_executable(${target} ${target}.cpp)
  target_link_libraries(${target} PRIVATE sensvla_io_fuzz)
endforeach()

# sensvla_io: MCAP recordings of ROS 2 CDR messages (SPEC §2) and the image
# codecs of camera frames. Torch-free sources; needs zstd, lz4, zlib (CRC-32),
# Fast-CDR, libjpeg-turbo and libpng, which the GPU machine's model-only build
# does not carry, hence the guard.
if(NOT SENSVLA_MODEL_ONLY)
  find_package(zstd REQUIRED)
  find_package(fastcdr REQUIRED)
  find_package(ZLIB REQUIRED)  # crc32_combine only
  # ISA-L (Debian libisal-dev): the CRC-32 of every chunk read and written.
  find_path(SENSVLA_ISAL_INCLUDE_DIR isa-l/crc.h REQUIRED)
  find_library(SENSVLA_ISAL_LIBRARY NAMES isal REQUIRED)
  find_package(PNG REQUIRED)
  find_package(PkgConfig QUIET)
  if(PkgConfig_FOUND)
    pkg_check_modules(SENSVLA_LZ4 QUIET IMPORTED_TARGET liblz4)
    pkg_check_modules(SENSVLA_TURBOJPEG QUIET IMPORTED_TARGET libturbojpeg)
  endif()
  sensvla_library(sensvla_io
    SOURCES
      cdr.cpp
      chunk_cache.cpp
      compression.cpp
      crc32.cpp
      image_codec.cpp
      inspect.cpp
      mcap_reader.cpp
      mcap_records.cpp
      mcap_writer.cpp
      msg_definitions.cpp
      ros_messages.cpp
      runtime_messages.cpp
      pointcloud.cpp
      sources.cpp
    DEPS sensvla_core zstd::libzstd_shared fastcdr ZLIB::ZLIB PNG::PNG)
  target_include_directories(sensvla_io PRIVATE ${SENSVLA_ISAL_INCLUDE_DIR})
  target_link_libraries(sensvla_io PUBLIC ${SENSVLA_ISAL_LIBRARY})
  if(TARGET PkgConfig::SENSVLA_LZ4)
    target_link_libraries(sensvla_io PUBLIC PkgConfig::SENSVLA_LZ4)
  else()
    find_library(SENSVLA_LZ4_LIBRARY NAMES lz4 REQUIRED)
    target_link_libraries(sensvla_io PUBLIC ${SENSVLA_LZ4_LIBRARY})
  endif()
  if(TARGET PkgConfig::SENSVLA_TURBOJPEG)
    target_link_libraries(sensvla_io PUBLIC PkgConfig::SENSVLA_TURBOJPEG)
  else()
    find_library(SENSVLA_TURBOJPEG_LIBRARY NAMES turbojpeg REQUIRED)
    target_link_libraries(sensvla_io PUBLIC ${SENSVLA_TURBOJPEG_LIBRARY})
  endif()
endif()

# Compiles through ccache when it is installed (SENSVLA_CCACHE=OFF to opt
# out). The base directory is the source tree, so a second clone of the same
# commit, wherever it lies, hits the cache: ccache rewrites the paths under it
# to relative ones. hash_dir=false keeps the working directory out of the
# hash (debug info then names the first clone's directory). The PCH needs
# the pch_defines and time_macros sloppiness for its users to hit.
option(SENSVLA_CCACHE "Compile through ccache when it is found" ON)
# Two builds share the cache (the main one and the Python module's
# position-independent sub-build), each with a ~0.7 GB precompiled torch
# header per flavour: ccache's default 5 GB evicts between CI runs.
set(SENSVLA_CCACHE_SIZE "20G" CACHE STRING "ccache max_size used by this build")
find_program(SENSVLA_CCACHE_PROGRAM ccache)
if(SENSVLA_CCACHE AND SENSVLA_CCACHE_PROGRAM)
  set(launcher ${CMAKE_COMMAND} -E env
      CCACHE_BASEDIR=${CMAKE_SOURCE_DIR}
      CCACHE_NOHASHDIR=1
      CCACHE_MAXSIZE=${SENSVLA_CCACHE_SIZE}
      CCACHE_SLOPPINESS=pch_defines,time_macros,include_file_mtime,include_file_ctime
      ${SENSVLA_CCACHE_PROGRAM})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${launcher})
  set(CMAKE_C_COMPILER_LAUNCHER ${launcher})
  message(STATUS "ccache: ${SENSVLA_CCACHE_PROGRAM} (base directory ${CMAKE_SOURCE_DIR})")
endif()

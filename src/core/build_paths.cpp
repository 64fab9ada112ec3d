// The only translation unit compiled with the build's absolute paths.
#include "core/build_paths.h"

namespace sensvla::build_paths {

const char* source_dir() { return SENSVLA_BUILD_SOURCE_DIR; }
const char* binary_dir() { return SENSVLA_BUILD_BINARY_DIR; }
const char* python() { return SENSVLA_BUILD_PYTHON; }

}  // namespace sensvla::build_paths

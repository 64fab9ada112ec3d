// Where this build's source and build trees are, for the tools that find
// their configs and helper scripts there (benchmarks, the demo, tests).
// Kept out of the global compile definitions and compiled into one
// translation unit, so that two clones of the same commit compile every
// other file with identical command lines and share the ccache entries.
#pragma once

#include <string>

namespace sensvla::build_paths {

// Absolute path of the source tree (no trailing slash).
const char* source_dir();
// Absolute path of the CMake build tree (no trailing slash).
const char* binary_dir();
// The pinned Python environment's interpreter the build was configured with
// (SENSVLA_PYTHON; requirements.txt), where the parity tests find their
// references; empty when the build used another LibTorch and no Python.
const char* python();

// SOURCE_DIR/relative.
std::string source_path(const std::string& relative);
// The Qwen3 tokenizer.json of the pinned npm package under third_party/,
// which the demo and the benchmarks use when none is given.
std::string qwen3_tokenizer_json();

}  // namespace sensvla::build_paths

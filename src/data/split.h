// Sequence-level train/validation split (SPEC §3): never by frame, so no
// recording contributes to both. Deterministic from the names and a seed:
// sequences are ranked by SHA-256 of "<seed>:<name>" and the first
// round(n * val_fraction) of that ranking are validation. Unlike a per-name
// hash threshold this gives the requested proportion exactly even for a
// handful of recordings. An explicit split file overrides it. Torch-free.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace sensvla::data {

enum class Split { Train, Val };
const char* split_name(Split s);  // "train" | "val"

std::map<std::string, Split> split_sequences(const std::vector<std::string>& names, double val_fraction, int64_t seed);

// {"train": [names], "val": [names]}: every name of `names` exactly once,
// no unknown names; errors name the file and the offending sequence.
std::map<std::string, Split> load_split_file(const std::string& path, const std::vector<std::string>& names);

}  // namespace sensvla::data

// Sequence-level train/validation split (SPEC §3): never by frame, so no
// recording contributes to both. Deterministic from the names and a seed:
// sequences are ranked by SHA-256 of "<seed>:<name>" and the first
// round(n * val_fraction) of that ranking are validation. Unlike a per-name
// hash threshold this gives the requested proportion exactly even for a
// handful of recordings. An explicit split file overrides it; one is
// written by hold_out_last_per_group() where both task groups must be in
// validation (the demo). Torch-free.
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

// A split as the lists of a split file, in file order.
struct SplitLists {
  std::vector<std::string> train, val;
};

struct GroupedSequence {
  std::string name, task_group;
};

// Holds out the tail of every task group: within each group, in name
// order, the last `val_per_group` sequences are validation and the rest
// training (a group with fewer goes to validation whole). Groups are listed
// in the order they first appear in `sequences`. A hash split of a handful
// of recordings may leave a group out of validation; this never does.
SplitLists hold_out_last_per_group(const std::vector<GroupedSequence>& sequences, int64_t val_per_group);

// Writes `split` as a split file (atomically) that load_split_file reads back.
void write_split_file(const std::string& path, const SplitLists& split);

}  // namespace sensvla::data

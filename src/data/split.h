// Sequence-level train / validation / test split (SPEC §3): never by frame,
// so no recording contributes to two splits. Training fits on train,
// checkpoint selection and early stopping look at validation, and every
// figure a report shows comes from test, which nothing before the report
// has seen. Deterministic from the names and a seed: sequences are ranked
// by SHA-256 of "<seed>:<name>"; the first round(n * test_fraction) of that
// ranking are test, the next round(n * val_fraction) validation, the rest
// training. Unlike a per-name hash threshold this gives the requested
// proportions exactly even for a handful of recordings. An explicit split
// file overrides it; one is written by hold_out_last_per_group() where every
// task group must be in validation and test (the demo). Torch-free.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace sensvla::data {

enum class Split { Train, Val, Test };
constexpr int kSplits = 3;
const char* split_name(Split s);  // "train" | "val" | "test"
// "train" | "val" | "test" -> Split; BadInput naming `what` (e.g. "--on") otherwise.
Split parse_split(const std::string& name, const std::string& what);

// Throws BadInput when the fractions are out of [0, 1] or sum above 1.
std::map<std::string, Split> split_sequences(const std::vector<std::string>& names, double val_fraction,
                                             double test_fraction, int64_t seed);

// {"train": [names], "val": [names], "test": [names]}: every name of `names`
// exactly once, no unknown names; errors name the file and the offending
// sequence. "test" may be absent (a file written before the test split
// existed): then the test split is empty, and whatever needs it says so.
std::map<std::string, Split> load_split_file(const std::string& path, const std::vector<std::string>& names);

// A split as the lists of a split file, in file order.
struct SplitLists {
  std::vector<std::string> train, val, test;
};

struct GroupedSequence {
  std::string name, task_group;
};

// Holds out the tail of every task group: within each group, in name
// order, the last `test_per_group` sequences are test, the
// `val_per_group` before them validation and the rest training (a group
// with fewer fills test first, then validation). Groups are listed in the
// order they first appear in `sequences`. A hash split of a handful of
// recordings may leave a group out of validation or test; this never does.
SplitLists hold_out_last_per_group(const std::vector<GroupedSequence>& sequences, int64_t val_per_group,
                                   int64_t test_per_group = 0);

// Writes `split` as a split file (atomically) that load_split_file reads back.
void write_split_file(const std::string& path, const SplitLists& split);

}  // namespace sensvla::data

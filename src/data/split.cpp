// Sequence-level split (see split.h).
#include "data/split.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/sha256.h"

namespace sensvla::data {

namespace {

constexpr Split kAllSplits[] = {Split::Train, Split::Val, Split::Test};

size_t share_of(double fraction, size_t n) {
  return static_cast<size_t>(std::lround(fraction * static_cast<double>(n)));
}

}  // namespace

const char* split_name(Split s) {
  switch (s) {
    case Split::Train: return "train";
    case Split::Val: return "val";
    case Split::Test: return "test";
  }
  return "?";
}

Split parse_split(const std::string& name, const std::string& what) {
  for (Split s : kAllSplits)
    if (name == split_name(s)) return s;
  throw_bad_input(what + ": \"" + name + "\", expected train, val or test");
}

std::map<std::string, Split> split_sequences(const std::vector<std::string>& names, double val_fraction,
                                             double test_fraction, int64_t seed) {
  if (!(val_fraction >= 0 && test_fraction >= 0 && val_fraction + test_fraction <= 1))
    throw_bad_input("data.val_fraction " + std::to_string(val_fraction) + " + data.test_fraction " +
                    std::to_string(test_fraction) + ": expected two fractions >= 0 that sum to at most 1");
  std::vector<std::pair<std::string, std::string>> ranked;  // (hash, name)
  for (const auto& n : names) {
    const std::string key = std::to_string(seed) + ":" + n;
    ranked.push_back({sha256_hex(key.data(), key.size()), n});
  }
  std::sort(ranked.begin(), ranked.end());
  // Rounded separately, so a sum that rounds above n leaves validation short, never test.
  const size_t test = std::min(share_of(test_fraction, names.size()), names.size());
  const size_t val = std::min(share_of(val_fraction, names.size()), names.size() - test);
  std::map<std::string, Split> out;
  for (size_t i = 0; i < ranked.size(); ++i)
    out[ranked[i].second] = i < test ? Split::Test : i < test + val ? Split::Val : Split::Train;
  return out;
}

SplitLists hold_out_last_per_group(const std::vector<GroupedSequence>& sequences, int64_t val_per_group,
                                   int64_t test_per_group) {
  std::vector<std::string> groups;
  std::map<std::string, std::vector<std::string>> names_of;
  for (const auto& s : sequences) {
    if (!names_of.count(s.task_group)) groups.push_back(s.task_group);
    names_of[s.task_group].push_back(s.name);
  }
  const auto count = [](int64_t n) { return static_cast<size_t>(std::max<int64_t>(n, 0)); };
  SplitLists split;
  for (const auto& group : groups) {
    auto& names = names_of[group];
    std::sort(names.begin(), names.end());
    const size_t test = std::min(count(test_per_group), names.size());
    const size_t val = std::min(count(val_per_group), names.size() - test);
    const size_t train = names.size() - test - val;
    for (size_t i = 0; i < names.size(); ++i) (i < train ? split.train : i < train + val ? split.val : split.test).push_back(names[i]);
  }
  return split;
}

void write_split_file(const std::string& path, const SplitLists& split) {
  const nlohmann::json j = {{split_name(Split::Train), split.train},
                            {split_name(Split::Val), split.val},
                            {split_name(Split::Test), split.test}};
  write_file_atomic(path, j.dump(2) + "\n");
}

std::map<std::string, Split> load_split_file(const std::string& path, const std::vector<std::string>& names) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(read_file(path));
  } catch (const nlohmann::json::exception& e) {
    throw_bad_input(path + ": not valid JSON: " + e.what());
  }
  if (!j.is_object()) throw_bad_input(path + ": expected an object {\"train\": [...], \"val\": [...], \"test\": [...]}");
  for (const auto& [key, value] : j.items())
    if (key != "train" && key != "val" && key != "test")
      throw_bad_input(path + ": key '" + key + "': unknown key (expected train, val and test)");
  std::map<std::string, Split> out;
  for (Split s : kAllSplits) {
    const char* key = split_name(s);
    if (s == Split::Test && !j.contains(key)) continue;  // a train/val file: no test split
    if (!j.contains(key) || !j[key].is_array()) throw_bad_input(path + ": key '" + key + "': expected an array of sequence names");
    for (const auto& v : j[key]) {
      if (!v.is_string()) throw_bad_input(path + ": key '" + key + "': expected sequence names (strings)");
      const std::string n = v.get<std::string>();
      if (std::find(names.begin(), names.end(), n) == names.end())
        throw_bad_input(path + ": key '" + key + "': unknown sequence '" + n + "'");
      if (!out.emplace(n, s).second) throw_bad_input(path + ": sequence '" + n + "' is listed twice");
    }
  }
  for (const auto& n : names)
    if (!out.count(n)) throw_bad_input(path + ": sequence '" + n + "' is in none of 'train', 'val' and 'test'");
  return out;
}

}  // namespace sensvla::data

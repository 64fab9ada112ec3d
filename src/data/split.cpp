// Sequence-level split (see split.h).
#include "data/split.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/sha256.h"

namespace sensvla::data {

const char* split_name(Split s) { return s == Split::Train ? "train" : "val"; }

std::map<std::string, Split> split_sequences(const std::vector<std::string>& names, double val_fraction, int64_t seed) {
  std::vector<std::pair<std::string, std::string>> ranked;  // (hash, name)
  for (const auto& n : names) {
    const std::string key = std::to_string(seed) + ":" + n;
    ranked.push_back({sha256_hex(key.data(), key.size()), n});
  }
  std::sort(ranked.begin(), ranked.end());
  const size_t val = static_cast<size_t>(std::lround(val_fraction * static_cast<double>(names.size())));
  std::map<std::string, Split> out;
  for (size_t i = 0; i < ranked.size(); ++i) out[ranked[i].second] = i < val ? Split::Val : Split::Train;
  return out;
}

SplitLists hold_out_last_per_group(const std::vector<GroupedSequence>& sequences, int64_t val_per_group) {
  std::vector<std::string> groups;
  std::map<std::string, std::vector<std::string>> names_of;
  for (const auto& s : sequences) {
    if (!names_of.count(s.task_group)) groups.push_back(s.task_group);
    names_of[s.task_group].push_back(s.name);
  }
  SplitLists split;
  for (const auto& group : groups) {
    auto& names = names_of[group];
    std::sort(names.begin(), names.end());
    const size_t train = names.size() > static_cast<size_t>(std::max<int64_t>(val_per_group, 0))
                             ? names.size() - static_cast<size_t>(std::max<int64_t>(val_per_group, 0))
                             : 0;
    for (size_t i = 0; i < names.size(); ++i) (i < train ? split.train : split.val).push_back(names[i]);
  }
  return split;
}

void write_split_file(const std::string& path, const SplitLists& split) {
  const nlohmann::json j = {{split_name(Split::Train), split.train}, {split_name(Split::Val), split.val}};
  write_file_atomic(path, j.dump(2) + "\n");
}

std::map<std::string, Split> load_split_file(const std::string& path, const std::vector<std::string>& names) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(read_file(path));
  } catch (const nlohmann::json::exception& e) {
    throw_bad_input(path + ": not valid JSON: " + e.what());
  }
  if (!j.is_object()) throw_bad_input(path + ": expected an object {\"train\": [...], \"val\": [...]}");
  std::map<std::string, Split> out;
  for (Split s : {Split::Train, Split::Val}) {
    const char* key = split_name(s);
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
    if (!out.count(n)) throw_bad_input(path + ": sequence '" + n + "' is in neither 'train' nor 'val'");
  return out;
}

}  // namespace sensvla::data

// Index cache next to the data (see index_cache.h).
#include "data/index_cache.h"

#include <sys/stat.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/sha256.h"

namespace sensvla::data {

namespace {

constexpr int kCacheVersion = 1;
constexpr uint64_t kTailBytes = 1 << 20;

std::string read_range(const std::string& path, uint64_t offset, uint64_t length) {
  std::ifstream in(path, std::ios::binary);
  in.seekg(static_cast<std::streamoff>(offset));
  std::string s(length, '\0');
  in.read(s.data(), static_cast<std::streamsize>(length));
  s.resize(static_cast<size_t>(in.gcount()));
  return s;
}

uint64_t le64(const std::string& s, size_t at) {
  uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | static_cast<uint8_t>(s[at + i]);
  return v;
}

nlohmann::json config_key(const DataConfig& c) {
  nlohmann::json j;
  DataConfig copy = c;
  auto put = [&](const char* name, const auto& value) { j[name] = value; };
  copy.visit(put);
  j.erase("val_fraction");  // the split is not part of a sequence's index
  j.erase("split_seed");
  return j;
}

}  // namespace

Fingerprint fingerprint_of(const std::string& path) {
  struct stat st{};
  if (stat(path.c_str(), &st) != 0) throw_bad_input(path + ": cannot stat");
  Fingerprint fp;
  fp.size = static_cast<uint64_t>(st.st_size);
  fp.mtime_ns = int64_t{st.st_mtim.tv_sec} * 1000000000 + st.st_mtim.tv_nsec;
  // Footer: opcode 0x02, u64 length, u64 summary_start, u64 summary_offset_start, u32 crc; then 8 magic bytes.
  uint64_t from = fp.size > kTailBytes ? fp.size - kTailBytes : 0;
  if (fp.size >= 37) {
    const std::string footer = read_range(path, fp.size - 37, 29);
    const uint64_t start = footer.size() == 29 && footer[0] == 0x02 ? le64(footer, 9) : 0;
    if (start > 0 && start < fp.size) from = start;
  }
  const std::string tail = read_range(path, from, fp.size - from);
  fp.summary_sha256 = sha256_hex(tail.data(), tail.size());
  return fp;
}

std::string cache_path(const std::string& dir, const std::string& sequence) { return dir + "/index/" + sequence + ".json"; }

nlohmann::json sequence_index_to_json(const SequenceIndex& s) {
  nlohmann::json j;
  j["name"] = s.name;
  j["path"] = s.path;
  j["task_group"] = s.task_group;
  nlohmann::json t0 = nlohmann::json::array(), reason = nlohmann::json::array();
  for (const auto& d : s.ticks) {
    t0.push_back(d.t0_ns);
    reason.push_back(static_cast<int>(d.reason));
  }
  j["tick_t0"] = t0;
  j["tick_reason"] = reason;
  j["kept"] = s.kept;
  j["kept_state"] = s.kept_state;
  j["kept_actions"] = s.kept_actions;
  j["problems"] = s.problems;
  j["calibration_problem"] = s.calibration_problem;
  j["backwards_steps"] = s.backwards_steps;
  j["discarded"] = s.discarded;
  return j;
}

SequenceIndex sequence_index_from_json(const nlohmann::json& j) {
  SequenceIndex s;
  s.name = j.at("name").get<std::string>();
  s.path = j.at("path").get<std::string>();
  s.task_group = j.at("task_group").get<std::string>();
  const auto t0 = j.at("tick_t0").get<std::vector<int64_t>>();
  const auto reason = j.at("tick_reason").get<std::vector<int>>();
  if (t0.size() != reason.size()) throw_bad_input("index cache: tick arrays differ in length");
  for (size_t i = 0; i < t0.size(); ++i) {
    if (reason[i] < -1 || reason[i] >= kDiscardReasons) throw_bad_input("index cache: bad discard reason");
    s.ticks.push_back({t0[i], static_cast<Discard>(reason[i])});
  }
  s.kept = j.at("kept").get<std::vector<int64_t>>();
  s.kept_state = j.at("kept_state").get<std::vector<float>>();
  s.kept_actions = j.at("kept_actions").get<std::vector<float>>();
  s.problems = j.at("problems").get<std::vector<std::string>>();
  s.calibration_problem = j.at("calibration_problem").get<std::string>();
  s.backwards_steps = j.at("backwards_steps").get<int64_t>();
  s.discarded = j.at("discarded").get<std::array<int64_t, kDiscardReasons>>();
  if (s.kept_state.size() != s.kept.size() * kStateDim) throw_bad_input("index cache: kept_state size");
  return s;
}

std::optional<SequenceIndex> load_cached_index(const std::string& file, const Fingerprint& fp, const DataConfig& config) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return std::nullopt;
  try {
    const nlohmann::json j = nlohmann::json::parse(in);
    const auto& f = j.at("fingerprint");
    const Fingerprint cached{f.at("size").get<uint64_t>(), f.at("mtime_ns").get<int64_t>(),
                             f.at("summary_sha256").get<std::string>()};
    if (j.at("version").get<int>() != kCacheVersion || !(cached == fp) || j.at("config") != config_key(config))
      return std::nullopt;
    return sequence_index_from_json(j.at("index"));
  } catch (const std::exception&) {
    return std::nullopt;  // derived data: a damaged entry is rebuilt, not reported as the user's error
  }
}

void save_cached_index(const std::string& file, const Fingerprint& fp, const DataConfig& config,
                       const SequenceIndex& index) {
  nlohmann::json j;
  j["version"] = kCacheVersion;
  j["fingerprint"] = {{"size", fp.size}, {"mtime_ns", fp.mtime_ns}, {"summary_sha256", fp.summary_sha256}};
  j["config"] = config_key(config);
  j["index"] = sequence_index_to_json(index);
  write_file_atomic(file, j.dump());
}

}  // namespace sensvla::data

// Dataset indexing, split and statistics (see dataset.h).
#include "data/dataset.h"

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <thread>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/log.h"
#include "core/progress.h"
#include "data/index_cache.h"
#include "data/sample.h"
#include "data/stats.h"

namespace fs = std::filesystem;

namespace sensvla::data {

SequenceIndex index_recording(const Recording& r, const DataConfig& config) {
  SequenceIndex s;
  s.name = r.name;
  s.path = r.path;
  s.task_group = r.task_group;
  s.ticks = sync_ticks(r, config);
  s.problems = r.problems;
  s.calibration_problem = r.calibration_problem;
  s.backwards_steps = static_cast<int64_t>(r.backwards.size());
  Sample sample;
  for (const auto& d : s.ticks) {
    if (d.reason != Discard::Kept) {
      ++s.discarded[static_cast<int>(d.reason)];
      continue;
    }
    assemble_lowdim(r, d.t0_ns, config, &sample);
    s.kept.push_back(d.t0_ns);
    s.kept_state.insert(s.kept_state.end(), sample.state.begin(), sample.state.end());
    s.kept_actions.insert(s.kept_actions.end(), sample.actions.begin(), sample.actions.end());
  }
  return s;
}

Dataset::Dataset(DatasetOptions options) : options_(std::move(options)) {
  options_.config.validate();
  std::error_code ec;
  if (!fs::is_directory(options_.dir, ec)) throw_bad_input(options_.dir + ": not a directory");
  for (const auto& e : fs::directory_iterator(options_.dir))
    if (e.is_regular_file() && e.path().extension() == ".mcap") paths_.push_back(e.path().string());
  std::sort(paths_.begin(), paths_.end());
  if (paths_.empty()) throw_bad_input(options_.dir + ": no .mcap recordings in the directory");
  build_index();
  assign_task_groups();
  std::vector<std::string> names;
  for (const auto& s : sequences_) names.push_back(s.name);
  splits_ = options_.split_file.empty()
                ? split_sequences(names, options_.config.val_fraction, options_.config.test_fraction,
                                  options_.config.split_seed)
                : load_split_file(options_.split_file, names);
}

void Dataset::build_index() {
  sequences_.resize(paths_.size());
  recordings_.resize(paths_.size());
  const std::string cache_dir = options_.dir + "/index";
  bool cache_writable = false;
  if (options_.use_cache) {
    std::error_code ec;
    fs::create_directories(cache_dir, ec);
    cache_writable = !ec;
    if (ec) {
      SENSVLA_LOG(Warn) << cache_dir << ": index cache disabled (" << ec.message() << ")";
    }
  }
  std::atomic<size_t> next{0};
  std::atomic<int> hits{0};
  std::mutex progress_mutex;
  Progress progress("index", static_cast<int64_t>(paths_.size()), {"recordings", options_.quiet});
  auto work = [&] {
    for (size_t i; (i = next.fetch_add(1)) < paths_.size();) {
      const std::string& path = paths_[i];
      const std::string name = fs::path(path).stem().string();
      std::optional<SequenceIndex> cached;
      Fingerprint fp;
      if (options_.use_cache) {
        fp = fingerprint_of(path);
        cached = load_cached_index(cache_path(options_.dir, name), fp, options_.config);
      }
      if (cached) {
        cached->path = path;
        sequences_[i] = std::move(*cached);
        ++hits;
      } else {
        try {
          // Kept: the time series are small (no payloads) and assembly needs them again.
          auto recording = std::make_shared<const Recording>(load_recording(path));
          sequences_[i] = index_recording(*recording, options_.config);
          recordings_[i] = std::move(recording);
          if (cache_writable) save_cached_index(cache_path(options_.dir, name), fp, options_.config, sequences_[i]);
        } catch (const Error& e) {
          // Not readable as MCAP at all: a report line and no samples, like
          // any other damage; the rest of the dataset is still usable.
          if (e.kind() != Error::Kind::BadInput) throw;
          sequences_[i] = SequenceIndex{};
          sequences_[i].name = name;
          sequences_[i].path = path;
          sequences_[i].problems.push_back(std::string(e.what()) + " (recording skipped)");
        }
      }
      std::lock_guard<std::mutex> lock(progress_mutex);
      progress.advance();
    }
  };
  const int n_threads = std::max(1, std::min<int>(options_.threads, static_cast<int>(paths_.size())));
  std::vector<std::thread> threads;
  std::exception_ptr failure;
  std::mutex failure_mutex;
  for (int t = 0; t < n_threads; ++t)
    threads.emplace_back([&] {
      try {
        work();
      } catch (...) {
        std::lock_guard<std::mutex> lock(failure_mutex);
        if (!failure) failure = std::current_exception();
        next = paths_.size();
      }
    });
  for (auto& t : threads) t.join();
  progress.finish();
  if (failure) std::rethrow_exception(failure);
  cache_hits_ = hits;
}

void Dataset::assign_task_groups() {
  if (options_.task_group_file.empty()) return;
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(read_file(options_.task_group_file));
  } catch (const nlohmann::json::exception& e) {
    throw_bad_input(options_.task_group_file + ": not valid JSON: " + e.what());
  }
  if (!j.is_object()) throw_bad_input(options_.task_group_file + ": expected an object {\"<sequence>\": \"<task group>\"}");
  for (auto& s : sequences_) {
    if (!s.task_group.empty() || !j.contains(s.name)) continue;  // metadata wins; the file is the fallback
    if (!j[s.name].is_string()) throw_bad_input(options_.task_group_file + ": key '" + s.name + "': expected a string");
    s.task_group = j[s.name].get<std::string>();
  }
}

std::vector<SampleRef> Dataset::samples(Split split) const {
  std::vector<SampleRef> out;
  for (size_t i = 0; i < sequences_.size(); ++i) {
    if (split_of(static_cast<int>(i)) != split) continue;
    for (size_t k = 0; k < sequences_[i].kept.size(); ++k)
      out.push_back({static_cast<int>(i), sequences_[i].kept[k], static_cast<int64_t>(k)});
  }
  return out;
}

NormStats Dataset::compute_stats() const {
  StatsAccumulator state({kStateNames.begin(), kStateNames.end()});
  StatsAccumulator action({kActionNames.begin(), kActionNames.end()});
  const size_t chunk = static_cast<size_t>(options_.config.chunk_length) * kActionDim;
  for (const auto& ref : samples(Split::Train)) {
    const SequenceIndex& s = sequences_[ref.sequence];
    const std::string where = s.path + ": t0 " + std::to_string(ref.t0);
    state.add(s.kept_state.data() + ref.kept * kStateDim, where);
    for (size_t k = 0; k < chunk; k += kActionDim) action.add(s.kept_actions.data() + ref.kept * chunk + k, where);
  }
  return {state.finish(options_.dir + ": state"), action.finish(options_.dir + ": action")};
}

std::shared_ptr<const Recording> Dataset::recording(int sequence) const {
  std::lock_guard<std::mutex> lock(mutex_);
  auto& r = recordings_.at(sequence);
  if (!r) r = std::make_shared<const Recording>(load_recording(sequences_[sequence].path));
  return r;
}

nlohmann::json Dataset::report() const {
  nlohmann::json j;
  int64_t ticks = 0;
  std::array<int64_t, kDiscardReasons> discarded{};
  nlohmann::json groups = nlohmann::json::object(), problems = nlohmann::json::array();
  nlohmann::json samples = {{"train", 0}, {"val", 0}, {"test", 0}}, sequences = samples;
  for (size_t i = 0; i < sequences_.size(); ++i) {
    const auto& s = sequences_[i];
    ticks += static_cast<int64_t>(s.ticks.size());
    for (int r = 0; r < kDiscardReasons; ++r) discarded[r] += s.discarded[r];
    const char* split = split_name(split_of(static_cast<int>(i)));
    const std::string group = s.task_group.empty() ? "unknown" : s.task_group;
    if (!groups.contains(group)) groups[group] = {{"train", 0}, {"val", 0}, {"test", 0}};
    const auto kept = static_cast<int64_t>(s.kept.size());
    groups[group][split] = groups[group][split].get<int64_t>() + kept;
    samples[split] = samples[split].get<int64_t>() + kept;
    sequences[split] = sequences[split].get<int64_t>() + 1;
    for (const auto& p : s.problems) problems.push_back(p);
    if (!s.calibration_problem.empty()) problems.push_back(s.path + ": calibration incomplete: " + s.calibration_problem);
  }
  j["sequences"] = sequences_.size();
  j["sequences_by_split"] = sequences;
  j["ticks"] = ticks;
  j["samples"] = samples;
  j["by_task_group"] = groups;
  nlohmann::json d = nlohmann::json::object();
  for (Discard r : discard_order()) d[discard_name(r)] = discarded[static_cast<int>(r)];
  j["discarded"] = d;
  j["problems"] = problems;
  j["cache"] = {{"hits", cache_hits_}, {"rebuilt", static_cast<int>(sequences_.size()) - cache_hits_}};
  return j;
}

}  // namespace sensvla::data

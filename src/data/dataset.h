// A dataset directory (SPEC §2: one .mcap per sequence) indexed into
// samples: per recording the sync decision of every tick (sync.h), the
// low-dimensional part of every kept sample (for statistics without
// touching the heavy streams), the task group, the split, and the damage
// report. Indexing runs one recording per thread and is cached in DIR/index/
// (index_cache.h). The time series of a recording indexed in this run stay
// in memory for assembly; one whose index came from the cache is loaded on
// first use. Torch-free.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "core/config.h"
#include "core/norm_stats.h"
#include "data/recording.h"
#include "data/split.h"
#include "data/sync.h"

namespace sensvla::data {

// What indexing keeps of one recording.
struct SequenceIndex {
  std::string name, path, task_group;
  std::vector<TickDecision> ticks;        // every command tick, stamp order
  std::vector<int64_t> kept;              // t0 of the kept ticks (K)
  std::vector<float> kept_state;          // (K, 20) physical s(t0)
  std::vector<float> kept_actions;        // (K, A, 6) physical chunks
  std::vector<std::string> problems;      // damage found while reading, one line each
  std::string calibration_problem;        // "" when complete
  int64_t backwards_steps = 0;
  std::array<int64_t, kDiscardReasons> discarded{};  // by reason, discard_order()
};

// Decisions and low-dim parts of every kept tick of a loaded recording.
SequenceIndex index_recording(const Recording& r, const DataConfig& config);

struct DatasetOptions {
  std::string dir;
  DataConfig config;
  std::string task_group_file;  // JSON {"<sequence>": "loading" | "driving"}: used where metadata has no scenario
  std::string split_file;       // JSON {"train": [...], "val": [...], "test": [...]}; "" = hash split from config
  bool use_cache = true;        // read/write DIR/index/
  int threads = 2;
  bool quiet = false;           // no progress bar
};

struct SampleRef {
  int sequence = 0;  // index into Dataset::sequences()
  int64_t t0 = 0;
  int64_t kept = 0;  // index into that sequence's kept arrays
};

class Dataset {
 public:
  // Indexes every *.mcap directly in options.dir (sorted by name). Throws
  // BadInput for a missing directory, no recordings, or a bad mapping/split file.
  explicit Dataset(DatasetOptions options);

  const DatasetOptions& options() const { return options_; }
  const std::vector<SequenceIndex>& sequences() const { return sequences_; }
  Split split_of(int sequence) const { return splits_.at(sequences_[sequence].name); }
  // Kept samples of a split, in (sequence, t0) order.
  std::vector<SampleRef> samples(Split split) const;
  // Statistics of s(t0) and of every chunk step over the training split only.
  NormStats compute_stats() const;
  // The recording of a sequence (time series only, no payloads), loaded on
  // first use unless indexing just did, and shared (thread-safe).
  std::shared_ptr<const Recording> recording(int sequence) const;

  int cache_hits() const { return cache_hits_; }
  // {"sequences", "sequences_by_split": {"train", "val", "test"}, "ticks", "samples": {"train", "val", "test"},
  //  "by_task_group": {g: {"train", "val", "test"}},
  //  "discarded": {reason: n}, "problems": [...], "cache": {...}}
  nlohmann::json report() const;

 private:
  void build_index();
  void assign_task_groups();

  DatasetOptions options_;
  std::vector<std::string> paths_;
  std::vector<SequenceIndex> sequences_;
  std::map<std::string, Split> splits_;
  int cache_hits_ = 0;
  mutable std::mutex mutex_;
  mutable std::vector<std::shared_ptr<const Recording>> recordings_;
};

}  // namespace sensvla::data

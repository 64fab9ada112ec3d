// The index cache: DIR/index/<sequence>.json holds a SequenceIndex together
// with the recording's fingerprint (size, mtime and SHA-256 of the MCAP
// summary section, or of the last MiB when the file has no summary) and
// the sync parameters it was computed with. A cache entry is used only when
// all of them match, so editing, re-recording or truncating a file, or
// changing DataConfig, rebuilds that sequence's index. Entries are written
// atomically. Torch-free.
#pragma once

#include <optional>
#include <string>

#include <nlohmann/json_fwd.hpp>

#include "core/config.h"
#include "data/dataset.h"

namespace sensvla::data {

struct Fingerprint {
  uint64_t size = 0;
  int64_t mtime_ns = 0;
  std::string summary_sha256;
  bool operator==(const Fingerprint& o) const {
    return size == o.size && mtime_ns == o.mtime_ns && summary_sha256 == o.summary_sha256;
  }
};

Fingerprint fingerprint_of(const std::string& mcap_path);
std::string cache_path(const std::string& dir, const std::string& sequence);

// The cached index if present and valid for this file and config; a corrupt
// cache file is treated as absent (it is derived data), never an error.
std::optional<SequenceIndex> load_cached_index(const std::string& cache_file, const Fingerprint& fp,
                                               const DataConfig& config);
void save_cached_index(const std::string& cache_file, const Fingerprint& fp, const DataConfig& config,
                       const SequenceIndex& index);

nlohmann::json sequence_index_to_json(const SequenceIndex& index);
SequenceIndex sequence_index_from_json(const nlohmann::json& j);

}  // namespace sensvla::data

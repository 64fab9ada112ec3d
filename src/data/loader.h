// Batches for training and evaluation: worker threads assemble samples
// (assembler.h), run the transform pipeline (transforms.h) and collate
// them into tensors, at most `prefetch` batches ahead of the consumer.
//
// Order is deterministic and independent of the number of workers: the
// epoch's sample order is a Fisher-Yates shuffle driven by a mt19937_64
// seeded from (seed, epoch) (std::shuffle is not specified across standard
// libraries); rank r of world_size takes positions r, r + world_size, ...,
// cut to the same count on every rank; batches are consecutive runs of that
// shard, the last partial one dropped when drop_last is set. A Position
// (epoch, next batch) saved with a checkpoint resumes exactly there, and
// per-sample transform randomness is seeded from (seed, epoch, position in
// the epoch), so a resumed run draws the same dropout masks.
//
// The workers' readers share one bounded cache of decompressed chunks
// (io/chunk_cache.h): samples of one sequence that lie close in time (every
// evaluation batch; training neighbours once the cache holds much of the
// split) decompress each chunk once instead of once per sample. The cache
// changes no byte of any batch.
//
// Legend: B batch, V = 2 views, H x W image, L history, A chunk, N points.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <torch/types.h>

#include "core/norm_stats.h"
#include "data/assembler.h"
#include "data/dataset.h"
#include "data/transforms.h"
#include "io/chunk_cache.h"

namespace sensvla::data {

struct Batch {
  torch::Tensor images;           // [B, V, H, W, 3] uint8 RGB; H = W = 0 when no sample has views
  torch::Tensor cameras_present;  // [B] bool
  torch::Tensor state;            // [B, 20] float, z-space when `normalized`
  torch::Tensor history;          // [B, L, 20] float, oldest first; dropped steps 0
  torch::Tensor history_keep;     // [B, L] bool
  torch::Tensor history_present;  // [B] bool
  torch::Tensor points;           // [N, 5] float: x, y, z (lidar_front at t0), intensity, time lag s
  torch::Tensor point_batch;      // [N] int64: sample of each point
  torch::Tensor actions;          // [B, A, 6] float, z-space when `normalized`
  std::vector<std::string> prompts, task_groups, sequences;  // (B)
  std::vector<int64_t> t0_ns;                                // (B)
  bool normalized = false;
  int64_t epoch = 0, index = 0;  // which batch of which epoch
  int64_t size() const { return static_cast<int64_t>(t0_ns.size()); }
};

// Collates samples of equal image size (BadInput otherwise) into a Batch.
Batch collate(const std::vector<Sample>& samples);

struct LoaderOptions {
  Split split = Split::Train;
  int batch_size = 16;
  int workers = 2;
  int prefetch = 4;  // batches built ahead of the consumer
  bool shuffle = true;
  uint64_t seed = 0;
  int rank = 0, world_size = 1;
  bool drop_last = true;
  bool with_lidar = true;  // false for the baseline model (no lidar loaded)
  int64_t stride = 1;      // > 1: only every stride-th sample of the split (evaluation subsampling)
  // Decompressed chunks kept for the workers (0: none). 512 MiB holds 128
  // chunks of the writer's 4 MiB, about two minutes of demo-preset
  // recording: all of a short split, and the chunks a sample's neighbours
  // need for longer ones.
  uint64_t chunk_cache_bytes = uint64_t{512} << 20;
  TransformOptions transforms;
};

struct LoaderPosition {
  int64_t epoch = 0;
  int64_t batch = 0;  // the next batch next() returns
};

class Loader {
 public:
  // `stats` may be null only when transforms.normalize is false.
  Loader(const Dataset& dataset, std::shared_ptr<const NormStats> stats, LoaderOptions options,
         LoaderPosition start = {});
  ~Loader();
  Loader(const Loader&) = delete;
  Loader& operator=(const Loader&) = delete;

  // The next batch of the current epoch, or nullopt at its end (the
  // position then moves to the start of the next epoch).
  std::optional<Batch> next();
  LoaderPosition position() const { return position_; }
  int64_t batches_per_epoch() const;
  // The samples (indices into dataset.samples(split)) of `epoch` for this rank, in order.
  std::vector<int64_t> epoch_order(int64_t epoch) const;
  // Stage times summed over all workers so far.
  StageTimes times() const;
  // Hits, misses and bytes of the chunk cache (all zero without one).
  io::ChunkCache::Stats chunk_cache_stats() const;

 private:
  struct Worker;
  void start_epoch();
  void stop_workers();
  void work(Worker& w);
  Batch build(Worker& w, int64_t batch);

  const Dataset& dataset_;
  std::shared_ptr<const NormStats> stats_;
  LoaderOptions options_;
  std::vector<SampleRef> refs_;
  std::vector<Transform> pipeline_;
  std::shared_ptr<io::ChunkCache> chunk_cache_;  // shared by the workers' readers; null when disabled
  LoaderPosition position_;

  // Epoch state shared with the workers (guarded by mutex_).
  std::vector<int64_t> order_;
  int64_t epoch_batches_ = 0, next_to_build_ = 0;
  bool running_ = false, stopping_ = false;
  std::map<int64_t, Batch> ready_;
  std::exception_ptr failure_;
  StageTimes times_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<std::unique_ptr<Worker>> workers_;
};

}  // namespace sensvla::data

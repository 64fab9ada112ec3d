// Batches for BEV pretraining: the labelled samples of a dataset split and
// a background stream that builds batches (cloud + labels on B's grid) on
// worker threads while the trainer steps.
//
// A sample is a kept tick of the dataset index (data/dataset.h, the policy's
// own samples) whose recording has a /ground_truth/bev map at most
// `max_label_age_s` before t0; ticks without one are counted, not used.
// Clouds and labels come from data::BevSampleAssembler (cameras are not
// read). Batch order is fixed by the list handed to the stream; the stream
// only decides which thread builds which batch, so results do not depend on
// the worker count.
//
// Legend: b batch, N points of the batch, H x W the BEV map.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <exception>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "core/config.h"
#include "data/bev_samples.h"
#include "data/dataset.h"
#include "lidar/bev_pretrain.h"

namespace sensvla::lidar {

struct BevSampleKey {
  int sequence = 0;  // index into Dataset::sequences()
  int64_t t0 = 0;
  int64_t map = 0;   // index into that sequence's BevIndex
};

struct BevBatch {
  torch::Tensor points;       // [N, 5] float32 (x, y, z, intensity, time lag), lidar_front at t0
  torch::Tensor batch_index;  // [N] int64 in [0, b)
  int64_t batch_size = 0;     // b
  BevLabels labels;           // [b, H, W] each
};

// The label grid of a config: B's grid (bev_shape), one cell per B cell.
data::LabelGrid label_grid(const LidarConfig& config);

class BevPretrainData {
 public:
  // Indexes the ground truth of every recording (one pass over the topic
  // each, `threads` at a time). BadInput when no recording has any.
  BevPretrainData(const data::Dataset& dataset, const LidarConfig& lidar, double max_label_age_s, int threads = 2,
                  data::GroundTruthGrid source = {});

  const data::Dataset& dataset() const { return dataset_; }
  const data::LabelGrid& grid() const { return grid_; }
  // Labelled samples of a split, (sequence, t0) order.
  const std::vector<BevSampleKey>& samples(data::Split split) const;
  // Kept ticks of a split without a map young enough.
  int64_t unlabelled(data::Split split) const;
  // Recordings without any /ground_truth/bev message (names).
  const std::vector<std::string>& without_ground_truth() const { return without_; }

  // A shuffled pass over the training samples (Fisher-Yates on
  // mt19937_64(mix(seed, epoch)), the loader's rule).
  std::vector<BevSampleKey> epoch_order(uint64_t seed, int64_t epoch) const;
  // `count` training samples drawn with replacement, the task group first
  // (uniformly over the groups present), then a sample of it (uniformly),
  // so a group with few recordings is not drowned by a large one.
  std::vector<BevSampleKey> balanced_draw(uint64_t seed, int64_t count) const;
  // Task group of a sample ("" when unknown).
  const std::string& task_group(const BevSampleKey& key) const;
  // `count` samples spread evenly over a split (all of them if fewer).
  std::vector<BevSampleKey> spread(data::Split split, int64_t count) const;

  std::shared_ptr<const data::BevIndex> index(int sequence) const { return indexes_.at(sequence); }
  const data::GroundTruthGrid& source() const { return source_; }

 private:
  const data::Dataset& dataset_;
  data::LabelGrid grid_;
  data::GroundTruthGrid source_;
  std::vector<std::shared_ptr<const data::BevIndex>> indexes_;  // by sequence
  std::vector<BevSampleKey> samples_[2];
  int64_t unlabelled_[2] = {0, 0};
  std::vector<std::string> without_;
};

// Builds the batches of `plan` in order, `workers` threads, at most
// `prefetch` batches ahead of the consumer. Errors of a worker are rethrown
// by next().
class BevBatchStream {
 public:
  BevBatchStream(const BevPretrainData& data, std::vector<std::vector<BevSampleKey>> plan, int workers = 2,
                 int prefetch = 3);
  ~BevBatchStream();
  BevBatchStream(const BevBatchStream&) = delete;
  BevBatchStream& operator=(const BevBatchStream&) = delete;

  // The next batch of the plan, or nullopt after the last.
  std::optional<BevBatch> next();
  // Seconds the workers spent building batches, summed.
  double build_seconds() const;

 private:
  struct Worker;
  void work(Worker& w);

  const BevPretrainData& data_;
  std::vector<std::vector<BevSampleKey>> plan_;
  int prefetch_;
  size_t next_to_build_ = 0, next_to_give_ = 0;
  bool stopping_ = false;
  double build_seconds_ = 0;
  std::map<size_t, BevBatch> ready_;
  std::exception_ptr failure_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<std::unique_ptr<Worker>> workers_;
};

// One batch built on the calling thread (tests; the stream uses the same
// code). `assemblers` caches one assembler per sequence across calls.
BevBatch build_bev_batch(const BevPretrainData& data, const std::vector<BevSampleKey>& keys,
                         std::map<int, std::unique_ptr<data::BevSampleAssembler>>* assemblers);

}  // namespace sensvla::lidar

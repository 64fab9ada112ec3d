// Labelled samples and the batch stream of BEV pretraining (see bev_pretrain_data.h).
#include "lidar/bev_pretrain_data.h"

#include <torch/torch.h>

#include <algorithm>
#include <atomic>
#include <cstring>
#include <random>

#include "core/error.h"
#include "core/splitmix.h"
#include "core/timer.h"
#include "data/sample.h"
#include "data/sync.h"
#include "lidar/encoder.h"

namespace sensvla::lidar {
namespace {

int split_slot(data::Split s) { return s == data::Split::Train ? 0 : 1; }

// Unbiased index in [0, n) by rejection: the draw is specified, not left to the library.
uint64_t draw_below(std::mt19937_64& rng, uint64_t n) {
  const uint64_t limit = UINT64_MAX - UINT64_MAX % n;
  uint64_t x;
  do x = rng(); while (x >= limit);
  return x % n;
}

}  // namespace

data::LabelGrid label_grid(const LidarConfig& config) {
  const BevShape shape = bev_shape(config);
  return {config.x_min, config.y_min, config.pillar_size * static_cast<double>(shape.stride),
          static_cast<int>(shape.width), static_cast<int>(shape.height)};
}

BevPretrainData::BevPretrainData(const data::Dataset& dataset, const LidarConfig& lidar, double max_label_age_s,
                                 int threads, data::GroundTruthGrid source)
    : dataset_(dataset), grid_(label_grid(lidar)), source_(source) {
  const auto& sequences = dataset.sequences();
  indexes_.resize(sequences.size());
  std::atomic<size_t> next{0};
  std::vector<std::exception_ptr> errors(sequences.size());
  auto work = [&] {
    for (size_t i; (i = next++) < sequences.size();) {
      try {
        indexes_[i] = std::make_shared<const data::BevIndex>(data::index_ground_truth_bev(sequences[i].path, source_));
      } catch (...) {
        errors[i] = std::current_exception();
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < std::max(1, threads); ++t) pool.emplace_back(work);
  for (auto& t : pool) t.join();
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);

  const int64_t max_age = data::seconds_ns(max_label_age_s);
  for (size_t i = 0; i < sequences.size(); ++i) {
    if (dataset.split_of(static_cast<int>(i)) == data::Split::Test) continue;  // held out for the policy's report
    const int slot = split_slot(dataset.split_of(static_cast<int>(i)));
    if (indexes_[i]->stamps.empty()) {
      without_.push_back(sequences[i].name);
      unlabelled_[slot] += static_cast<int64_t>(sequences[i].kept.size());
      continue;
    }
    for (int64_t t0 : sequences[i].kept) {
      const int64_t map = data::bev_map_for(*indexes_[i], t0, max_age);
      if (map < 0) {
        ++unlabelled_[slot];
        continue;
      }
      samples_[slot].push_back({static_cast<int>(i), t0, map});
    }
  }
  if (without_.size() == sequences.size()) {
    throw_bad_input(dataset.options().dir + ": no recording has " + data::kGroundTruthBevTopic +
                    " messages (BEV pretraining needs the simulator's ground truth: sensvla simulate)");
  }
}

const std::vector<BevSampleKey>& BevPretrainData::samples(data::Split split) const {
  return samples_[split_slot(split)];
}

int64_t BevPretrainData::unlabelled(data::Split split) const { return unlabelled_[split_slot(split)]; }

std::vector<BevSampleKey> BevPretrainData::epoch_order(uint64_t seed, int64_t epoch) const {
  std::vector<BevSampleKey> all = samples(data::Split::Train);
  std::mt19937_64 rng(derive_seed(seed, static_cast<uint64_t>(epoch)));
  for (size_t i = all.size(); i > 1; --i) std::swap(all[i - 1], all[draw_below(rng, i)]);
  return all;
}

const std::string& BevPretrainData::task_group(const BevSampleKey& key) const {
  return dataset_.sequences().at(static_cast<size_t>(key.sequence)).task_group;
}

std::vector<BevSampleKey> BevPretrainData::balanced_draw(uint64_t seed, int64_t count) const {
  std::map<std::string, std::vector<BevSampleKey>> groups;
  for (const auto& k : samples(data::Split::Train)) groups[task_group(k)].push_back(k);
  std::vector<const std::vector<BevSampleKey>*> pools;
  for (const auto& [name, keys] : groups) pools.push_back(&keys);
  std::vector<BevSampleKey> out;
  if (pools.empty()) return out;
  std::mt19937_64 rng(derive_seed(seed, 0x62616c616e6365ull));  // "balance"
  for (int64_t i = 0; i < count; ++i) {
    const auto& pool = *pools[draw_below(rng, pools.size())];
    out.push_back(pool[draw_below(rng, pool.size())]);
  }
  return out;
}

std::vector<BevSampleKey> BevPretrainData::spread(data::Split split, int64_t count) const {
  const auto& all = samples(split);
  const int64_t n = static_cast<int64_t>(all.size());
  if (count >= n) return all;
  std::vector<BevSampleKey> out;
  for (int64_t k = 0; k < count; ++k) out.push_back(all[static_cast<size_t>((2 * k + 1) * n / (2 * count))]);
  return out;
}

BevBatch build_bev_batch(const BevPretrainData& data, const std::vector<BevSampleKey>& keys,
                         std::map<int, std::unique_ptr<data::BevSampleAssembler>>* assemblers) {
  const data::LabelGrid& g = data.grid();
  const int64_t b = static_cast<int64_t>(keys.size()), cells = int64_t{g.width} * g.height;
  auto occupancy = torch::empty({b, g.height, g.width});
  auto cls = torch::empty({b, g.height, g.width}, torch::kInt64);
  auto height = torch::empty({b, g.height, g.width});
  auto valid = torch::empty({b, g.height, g.width}, torch::kBool);
  std::vector<std::vector<float>> clouds(keys.size());
  data::BevLabelMap labels;
  for (int64_t i = 0; i < b; ++i) {
    const BevSampleKey& k = keys[i];
    auto& assembler = (*assemblers)[k.sequence];
    if (!assembler) {
      assembler = std::make_unique<data::BevSampleAssembler>(data.dataset().recording(k.sequence), data.index(k.sequence),
                                                             data.dataset().options().config, data.source());
    }
    assembler->assemble(k.t0, k.map, g, &clouds[i], &labels);
    float* occ = occupancy[i].data_ptr<float>();
    int64_t* c = cls[i].data_ptr<int64_t>();
    float* h = height[i].data_ptr<float>();
    bool* v = valid[i].data_ptr<bool>();
    for (int64_t j = 0; j < cells; ++j) {
      occ[j] = labels.occupancy[j];
      c[j] = labels.cls[j];
      h[j] = labels.ground[j];
      v[j] = labels.valid[j] != 0;
    }
  }
  int64_t n = 0;
  for (const auto& c : clouds) n += static_cast<int64_t>(c.size()) / data::kPointFeatures;
  BevBatch batch;
  batch.points = torch::empty({n, data::kPointFeatures});
  batch.batch_index = torch::empty({n}, torch::kInt64);
  float* p = batch.points.data_ptr<float>();
  int64_t* bi = batch.batch_index.data_ptr<int64_t>();
  for (int64_t i = 0; i < b; ++i) {
    const size_t m = clouds[i].size() / data::kPointFeatures;
    std::memcpy(p, clouds[i].data(), clouds[i].size() * sizeof(float));
    std::fill(bi, bi + m, i);
    p += clouds[i].size();
    bi += m;
  }
  batch.batch_size = b;
  batch.labels = {occupancy, cls, height, valid};
  return batch;
}

struct BevBatchStream::Worker {
  std::map<int, std::unique_ptr<data::BevSampleAssembler>> assemblers;
  std::thread thread;
};

BevBatchStream::BevBatchStream(const BevPretrainData& data, std::vector<std::vector<BevSampleKey>> plan, int workers,
                               int prefetch)
    : data_(data), plan_(std::move(plan)), prefetch_(std::max(1, prefetch)) {
  for (int i = 0; i < std::max(1, workers); ++i) {
    workers_.push_back(std::make_unique<Worker>());
    Worker* w = workers_.back().get();
    w->thread = std::thread([this, w] { work(*w); });
  }
}

BevBatchStream::~BevBatchStream() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  cv_.notify_all();
  for (auto& w : workers_) w->thread.join();
}

void BevBatchStream::work(Worker& w) {
  for (;;) {
    size_t index;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait(lock, [&] {
        return stopping_ || failure_ || next_to_build_ >= plan_.size() ||
               next_to_build_ < next_to_give_ + static_cast<size_t>(prefetch_);
      });
      if (stopping_ || failure_ || next_to_build_ >= plan_.size()) return;
      index = next_to_build_++;
    }
    try {
      Stopwatch watch;
      BevBatch batch = build_bev_batch(data_, plan_[index], &w.assemblers);
      std::lock_guard<std::mutex> lock(mutex_);
      build_seconds_ += watch.seconds();
      ready_.emplace(index, std::move(batch));
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!failure_) failure_ = std::current_exception();
    }
    cv_.notify_all();
  }
}

std::optional<BevBatch> BevBatchStream::next() {
  std::unique_lock<std::mutex> lock(mutex_);
  if (next_to_give_ >= plan_.size()) return std::nullopt;
  cv_.wait(lock, [&] { return failure_ || ready_.count(next_to_give_); });
  if (failure_) std::rethrow_exception(failure_);
  BevBatch batch = std::move(ready_.at(next_to_give_));
  ready_.erase(next_to_give_++);
  lock.unlock();
  cv_.notify_all();
  return batch;
}

double BevBatchStream::build_seconds() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return build_seconds_;
}

}  // namespace sensvla::lidar

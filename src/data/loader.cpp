// Worker threads, deterministic order and collation (see loader.h).
#include "data/loader.h"

#include <algorithm>
#include <cstring>

#include "core/error.h"
#include "core/splitmix.h"
#include "core/timer.h"

namespace sensvla::data {

namespace {

torch::Tensor bools(const std::vector<uint8_t>& v, std::vector<int64_t> shape) {
  auto t = torch::empty(shape, torch::kBool);
  std::memcpy(t.data_ptr<bool>(), v.data(), v.size());
  return t;
}

torch::Tensor floats(const std::vector<float>& v, std::vector<int64_t> shape) {
  auto t = torch::empty(shape, torch::kFloat32);
  std::memcpy(t.data_ptr<float>(), v.data(), v.size() * sizeof(float));
  return t;
}

// Image size shared by every sample that has views; BadInput when they differ.
std::pair<int, int> common_image_size(const std::vector<Sample>& samples) {
  int w = 0, h = 0;
  for (const auto& s : samples) {
    if (!s.cameras_present) continue;
    for (const auto& img : s.cameras) {
      if (w == 0 && h == 0) std::tie(w, h) = std::make_pair(img.width, img.height);
      if (img.width != w || img.height != h)
        throw_bad_input("collate: " + s.sequence + " at t0 " + std::to_string(s.t0_ns) + ": image " +
                        std::to_string(img.width) + "x" + std::to_string(img.height) + ", expected " +
                        std::to_string(w) + "x" + std::to_string(h) + " (set a resize transform)");
    }
  }
  return {w, h};
}

}  // namespace

Batch collate(const std::vector<Sample>& samples) {
  const int64_t b = static_cast<int64_t>(samples.size());
  if (b == 0) throw_internal("collate: empty batch");
  const int64_t l = static_cast<int64_t>(samples[0].history_keep.size());
  const int64_t a = static_cast<int64_t>(samples[0].actions.size()) / kActionDim;
  const auto [w, h] = common_image_size(samples);
  Batch out;
  out.images = torch::zeros({b, Topics::kCameras, h, w, 3}, torch::kUInt8);
  std::vector<uint8_t> cams, keep, present;
  std::vector<float> state, history, actions;
  // Points go straight into their tensor: at ~80 k points per sample an
  // intermediate vector doubled the bytes touched (and page-faulted) per batch.
  int64_t n = 0;
  for (const Sample& s : samples) n += s.point_count();
  out.points = torch::empty({n, kPointFeatures}, torch::kFloat32);
  out.point_batch = torch::empty({n}, torch::kInt64);
  float* point_out = out.points.data_ptr<float>();
  int64_t* batch_out = out.point_batch.data_ptr<int64_t>();
  for (int64_t i = 0; i < b; ++i) {
    const Sample& s = samples[i];
    if (s.history_keep.size() != size_t(l) || s.actions.size() != size_t(a * kActionDim))
      throw_internal("collate: samples of one batch differ in history or chunk length");
    cams.push_back(s.cameras_present);
    if (s.cameras_present)
      for (int v = 0; v < Topics::kCameras; ++v)
        std::memcpy(out.images[i][v].data_ptr<uint8_t>(), s.cameras[v].pixels.data(), s.cameras[v].pixels.size());
    state.insert(state.end(), s.state.begin(), s.state.end());
    history.insert(history.end(), s.history.begin(), s.history.end());
    keep.insert(keep.end(), s.history_keep.begin(), s.history_keep.end());
    present.push_back(s.history_present);
    actions.insert(actions.end(), s.actions.begin(), s.actions.end());
    std::memcpy(point_out, s.points.data(), s.points.size() * sizeof(float));
    point_out += s.points.size();
    batch_out = std::fill_n(batch_out, s.point_count(), i);
    out.prompts.push_back(s.prompt);
    out.task_groups.push_back(s.task_group);
    out.sequences.push_back(s.sequence);
    out.t0_ns.push_back(s.t0_ns);
  }
  out.cameras_present = bools(cams, {b});
  out.state = floats(state, {b, kStateDim});
  out.history = floats(history, {b, l, kStateDim});
  out.history_keep = bools(keep, {b, l});
  out.history_present = bools(present, {b});
  out.actions = floats(actions, {b, a, kActionDim});
  out.normalized = samples[0].normalized;
  return out;
}

struct Loader::Worker {
  std::map<int, std::unique_ptr<SampleAssembler>> assemblers;  // by sequence
  // Reused from batch to batch: their point and pixel buffers keep their
  // capacity, so assembling a batch does not grow (and page-fault) ~1.5 MB
  // per sample afresh. assemble() overwrites every field.
  std::vector<Sample> samples;
  StageTimes times;
  std::thread thread;
};

Loader::Loader(const Dataset& dataset, std::shared_ptr<const NormStats> stats, LoaderOptions options,
               LoaderPosition start)
    : dataset_(dataset), stats_(std::move(stats)), options_(std::move(options)), position_(start) {
  const auto& o = options_;
  if (o.batch_size < 1 || o.workers < 1 || o.prefetch < 1)
    throw_bad_input("loader: batch_size, workers and prefetch must be >= 1");
  if (o.world_size < 1 || o.rank < 0 || o.rank >= o.world_size)
    throw_bad_input("loader: rank " + std::to_string(o.rank) + " is outside world_size " + std::to_string(o.world_size));
  refs_ = dataset_.samples(o.split);
  if (o.stride > 1) {  // every stride-th sample of the split, in order
    std::vector<SampleRef> kept;
    for (size_t i = 0; i < refs_.size(); i += static_cast<size_t>(o.stride)) kept.push_back(refs_[i]);
    refs_ = std::move(kept);
  }
  pipeline_ = make_pipeline(o.transforms, stats_);
  if (o.chunk_cache_bytes > 0) chunk_cache_ = std::make_shared<io::ChunkCache>(o.chunk_cache_bytes);
  if (position_.batch < 0 || position_.batch > batches_per_epoch())
    throw_bad_input("loader: resume position batch " + std::to_string(position_.batch) + " is outside the epoch's " +
                    std::to_string(batches_per_epoch()) + " batches");
}

Loader::~Loader() { stop_workers(); }

int64_t Loader::batches_per_epoch() const {
  const int64_t shard = static_cast<int64_t>(refs_.size()) / options_.world_size;
  return options_.drop_last ? shard / options_.batch_size : (shard + options_.batch_size - 1) / options_.batch_size;
}

std::vector<int64_t> Loader::epoch_order(int64_t epoch) const {
  std::vector<int64_t> all(refs_.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int64_t>(i);
  if (options_.shuffle) {
    std::mt19937_64 rng(derive_seed(options_.seed, static_cast<uint64_t>(epoch)));
    for (size_t i = all.size(); i > 1; --i) {
      // Unbiased index in [0, i) by rejection (mt19937_64 output is specified; the draw must be too).
      const uint64_t limit = UINT64_MAX - UINT64_MAX % i;
      uint64_t x;
      do x = rng(); while (x >= limit);
      std::swap(all[i - 1], all[x % i]);
    }
  }
  const size_t per_rank = all.size() / options_.world_size;
  std::vector<int64_t> mine;
  for (size_t k = 0; k < per_rank; ++k) mine.push_back(all[k * options_.world_size + options_.rank]);
  return mine;
}

void Loader::start_epoch() {
  stop_workers();
  order_ = epoch_order(position_.epoch);
  epoch_batches_ = batches_per_epoch();
  next_to_build_ = position_.batch;
  ready_.clear();
  failure_ = nullptr;
  stopping_ = false;
  running_ = true;
  for (int i = 0; i < options_.workers; ++i) {
    workers_.push_back(std::make_unique<Worker>());
    Worker* w = workers_.back().get();
    w->thread = std::thread([this, w] { work(*w); });
  }
}

void Loader::stop_workers() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  cv_.notify_all();
  for (auto& w : workers_)
    if (w->thread.joinable()) w->thread.join();
  workers_.clear();
}

void Loader::work(Worker& w) {
  for (;;) {
    int64_t b;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      // Bounded prefetch: build at most `prefetch` batches past the consumer.
      cv_.wait(lock, [&] {
        return stopping_ || next_to_build_ >= epoch_batches_ || next_to_build_ < position_.batch + options_.prefetch;
      });
      if (stopping_ || next_to_build_ >= epoch_batches_) return;
      b = next_to_build_++;
    }
    try {
      w.times = StageTimes{};
      Batch batch = build(w, b);
      std::lock_guard<std::mutex> lock(mutex_);
      ready_.emplace(b, std::move(batch));
      times_.read_s += w.times.read_s;
      times_.decode_s += w.times.decode_s;
      times_.lidar_s += w.times.lidar_s;
      times_.lowdim_s += w.times.lowdim_s;
      times_.transform_s += w.times.transform_s;
      times_.collate_s += w.times.collate_s;
      times_.samples += w.times.samples;
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!failure_) failure_ = std::current_exception();
      stopping_ = true;
    }
    cv_.notify_all();
  }
}

Batch Loader::build(Worker& w, int64_t b) {
  const int64_t first = b * options_.batch_size;
  const int64_t last = std::min<int64_t>(first + options_.batch_size, static_cast<int64_t>(order_.size()));
  std::vector<Sample>& samples = w.samples;
  samples.resize(static_cast<size_t>(last - first));
  for (int64_t k = first; k < last; ++k) {
    const SampleRef& ref = refs_[order_[k]];
    auto& assembler = w.assemblers[ref.sequence];
    if (!assembler)
      assembler = std::make_unique<SampleAssembler>(dataset_.recording(ref.sequence), dataset_.options().config,
                                                    chunk_cache_);
    Sample& s = samples[k - first];
    assembler->assemble(ref.t0, &s, options_.with_lidar, &w.times);
    // Seeded by the sample's position in the whole epoch (all ranks), so ranks draw independently.
    const uint64_t global = static_cast<uint64_t>(k) * options_.world_size + options_.rank;
    Rng rng(sample_seed(options_.seed, position_.epoch, global));
    Stopwatch watch;
    run_pipeline(pipeline_, s, rng);
    w.times.transform_s += watch.seconds();
  }
  Stopwatch watch;
  Batch batch = collate(samples);
  w.times.collate_s += watch.seconds();
  batch.epoch = position_.epoch;
  batch.index = b;
  return batch;
}

std::optional<Batch> Loader::next() {
  if (!running_) start_epoch();
  std::unique_lock<std::mutex> lock(mutex_);
  if (position_.batch >= epoch_batches_) {
    lock.unlock();
    stop_workers();
    running_ = false;
    position_ = {position_.epoch + 1, 0};
    return std::nullopt;
  }
  cv_.wait(lock, [&] { return failure_ || ready_.count(position_.batch); });
  if (failure_) std::rethrow_exception(failure_);
  Batch batch = std::move(ready_.at(position_.batch));
  ready_.erase(position_.batch);
  ++position_.batch;
  lock.unlock();
  cv_.notify_all();
  return batch;
}

StageTimes Loader::times() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return times_;
}

io::ChunkCache::Stats Loader::chunk_cache_stats() const {
  return chunk_cache_ ? chunk_cache_->stats() : io::ChunkCache::Stats{};
}

}  // namespace sensvla::data

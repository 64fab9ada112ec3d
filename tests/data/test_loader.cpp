// The batch loader: collation shapes, order independent of the number of
// workers, disjoint rank shards that cover the epoch, exact resumption, the
// per-sample transform randomness tied to the position, and batches that the
// chunk cache leaves bit-identical.
#include <gtest/gtest.h>

#include <cstring>
#include <set>

#include "data/dataset.h"
#include "data/loader.h"
#include "data_test_util.h"
#include "test_util.h"

namespace sensvla::data {
namespace {

class LoaderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    for (int i = 0; i < 3; ++i) {
      testing::Fixture f;
      f.duration_s = 4.6;  // 15 kept ticks each
      f.speed = 1.0 + i;
      testing::write_fixture(dir_.file("seq_" + std::to_string(i) + ".mcap"), f);
    }
    DatasetOptions o;
    o.dir = dir_.path();
    o.quiet = true;
    o.config.val_fraction = 0;
    o.config.test_fraction = 0;  // every sequence trains: the counts below are the whole fixture's
    dataset_ = std::make_unique<Dataset>(o);
    stats_ = std::make_shared<const NormStats>(dataset_->compute_stats());
  }
  LoaderOptions options(int workers) const {
    LoaderOptions o;
    o.batch_size = 4;
    o.workers = workers;
    o.prefetch = 2;
    o.seed = 11;
    o.transforms.history_step_dropout = 0.3;
    return o;
  }
  // (t0, sequence) of every sample in order, plus a checksum of the dropout masks.
  static std::vector<std::pair<std::string, int64_t>> drain(Loader& l, int64_t* masks = nullptr) {
    std::vector<std::pair<std::string, int64_t>> out;
    while (auto b = l.next()) {
      for (int64_t i = 0; i < b->size(); ++i) out.push_back({b->sequences[i], b->t0_ns[i]});
      if (masks) *masks += b->history_keep.sum().item<int64_t>() * 1000003 + b->index;
    }
    return out;
  }
  testing::TempDir dir_;
  std::unique_ptr<Dataset> dataset_;
  std::shared_ptr<const NormStats> stats_;
};

TEST_F(LoaderTest, BatchShapesAndContents) {
  Loader l(*dataset_, stats_, options(2));
  ASSERT_EQ(dataset_->samples(Split::Train).size(), 45u);
  EXPECT_EQ(l.batches_per_epoch(), 11);  // 45 / 4, last partial batch dropped
  auto b = l.next();
  ASSERT_TRUE(b);
  EXPECT_EQ(b->images.sizes(), (std::vector<int64_t>{4, 2, 12, 16, 3}));
  EXPECT_EQ(b->images.scalar_type(), torch::kUInt8);
  EXPECT_EQ(b->state.sizes(), (std::vector<int64_t>{4, 20}));
  EXPECT_EQ(b->history.sizes(), (std::vector<int64_t>{4, 10, 20}));
  EXPECT_EQ(b->history_keep.sizes(), (std::vector<int64_t>{4, 10}));
  EXPECT_EQ(b->actions.sizes(), (std::vector<int64_t>{4, 10, 6}));
  EXPECT_EQ(b->points.size(1), 5);
  EXPECT_EQ(b->point_batch.size(0), b->points.size(0));
  EXPECT_TRUE(b->normalized);
  // point_batch is sorted and names every sample.
  const auto pb = b->point_batch;
  EXPECT_EQ(pb.min().item<int64_t>(), 0);
  EXPECT_EQ(pb.max().item<int64_t>(), 3);
  // Dropped steps are zero in z-space too.
  const auto dropped = b->history_keep.logical_not().unsqueeze(-1).expand({4, 10, 20});
  EXPECT_EQ(b->history.masked_select(dropped).abs().sum().item<float>(), 0.f);
  EXPECT_GT(b->history_keep.logical_not().sum().item<int64_t>(), 0);
}

TEST_F(LoaderTest, OrderDoesNotDependOnWorkersAndChangesPerEpoch) {
  Loader one(*dataset_, stats_, options(1)), two(*dataset_, stats_, options(2));
  int64_t m1 = 0, m2 = 0;
  const auto a = drain(one, &m1), b = drain(two, &m2);
  EXPECT_EQ(a, b);
  EXPECT_EQ(m1, m2);  // same dropout draws
  EXPECT_EQ(a.size(), 44u);
  EXPECT_EQ(one.position().epoch, 1);
  const auto next_epoch = drain(one);
  EXPECT_NE(a, next_epoch);
  std::set<std::pair<std::string, int64_t>> distinct(a.begin(), a.end());
  EXPECT_EQ(distinct.size(), a.size());
}

TEST_F(LoaderTest, RankShardsAreDisjointAndEqual) {
  std::set<std::pair<std::string, int64_t>> seen;
  size_t per_rank = 0;
  for (int rank = 0; rank < 3; ++rank) {
    LoaderOptions o = options(1);
    o.rank = rank;
    o.world_size = 3;
    o.batch_size = 5;
    Loader l(*dataset_, stats_, o);
    const auto s = drain(l);
    if (rank == 0) per_rank = s.size();
    EXPECT_EQ(s.size(), per_rank);
    for (const auto& x : s) EXPECT_TRUE(seen.insert(x).second) << "sample on two ranks";
  }
  EXPECT_EQ(seen.size(), 45u);  // 15 per rank: every sample once
  LoaderOptions bad = options(1);
  bad.rank = 3;
  bad.world_size = 3;
  EXPECT_NE(testing::error_of([&] { Loader(*dataset_, stats_, bad); }).find("outside world_size"), std::string::npos);
}

TEST_F(LoaderTest, ResumesExactlyAtTheSavedPosition) {
  Loader full(*dataset_, stats_, options(2));
  int64_t masks_full = 0;
  const auto all = drain(full, &masks_full);
  Loader first(*dataset_, stats_, options(2));
  std::vector<std::pair<std::string, int64_t>> head;
  for (int k = 0; k < 4; ++k) {
    auto b = first.next();
    for (int64_t i = 0; i < b->size(); ++i) head.push_back({b->sequences[i], b->t0_ns[i]});
  }
  const LoaderPosition saved = first.position();
  EXPECT_EQ(saved.batch, 4);
  Loader resumed(*dataset_, stats_, options(1), saved);
  auto tail = drain(resumed);
  head.insert(head.end(), tail.begin(), tail.end());
  EXPECT_EQ(head, all);
}

// Every tensor and label of two batches, bit for bit.
void expect_same_batch(const Batch& a, const Batch& b, const std::string& what) {
  EXPECT_EQ(a.sequences, b.sequences) << what;
  EXPECT_EQ(a.t0_ns, b.t0_ns) << what;
  EXPECT_EQ(a.prompts, b.prompts) << what;
  EXPECT_EQ(a.task_groups, b.task_groups) << what;
  const std::vector<std::pair<const char*, std::pair<torch::Tensor, torch::Tensor>>> tensors = {
      {"images", {a.images, b.images}},   {"cameras_present", {a.cameras_present, b.cameras_present}},
      {"state", {a.state, b.state}},      {"history", {a.history, b.history}},
      {"history_keep", {a.history_keep, b.history_keep}},
      {"history_present", {a.history_present, b.history_present}},
      {"points", {a.points, b.points}},   {"point_batch", {a.point_batch, b.point_batch}},
      {"actions", {a.actions, b.actions}}};
  for (const auto& [name, t] : tensors) {
    ASSERT_EQ(t.first.sizes(), t.second.sizes()) << what << ": " << name;
    // Bitwise, NaN-safe: compare the bytes, not the values.
    auto x = t.first.contiguous(), y = t.second.contiguous();
    EXPECT_EQ(std::memcmp(x.data_ptr(), y.data_ptr(), x.numel() * x.element_size()), 0) << what << ": " << name;
  }
}

// Recordings of many small chunks, so that a sample spans several and a
// small cache must evict: with no cache, a cache smaller than the data and
// a cache holding everything, every batch is the same to the last bit.
TEST(LoaderChunkCache, CachedBatchesEqualUncachedOnes) {
  testing::TempDir dir;
  for (int i = 0; i < 2; ++i) {
    testing::Fixture f;
    f.duration_s = 4.6;
    f.speed = 1.0 + i;
    f.points_per_sweep = 200;
    f.writer.chunk_size = 16 << 10;
    testing::write_fixture(dir.file("seq_" + std::to_string(i) + ".mcap"), f);
  }
  DatasetOptions d;
  d.dir = dir.path();
  d.quiet = true;
  d.config.val_fraction = 0;
  Dataset dataset(d);
  auto stats = std::make_shared<const NormStats>(dataset.compute_stats());
  auto run = [&](uint64_t cache_bytes, bool shuffle, int workers, io::ChunkCache::Stats* cache = nullptr) {
    LoaderOptions o;
    o.batch_size = 3;
    o.workers = workers;
    o.shuffle = shuffle;
    o.seed = 5;
    o.transforms.history_step_dropout = 0.2;
    o.chunk_cache_bytes = cache_bytes;
    Loader l(dataset, stats, o);
    std::vector<Batch> out;
    while (auto b = l.next()) out.push_back(std::move(*b));
    if (cache) *cache = l.chunk_cache_stats();
    return out;
  };
  for (bool shuffle : {false, true}) {
    const auto plain = run(0, shuffle, 1);
    ASSERT_GE(plain.size(), 8u);
    ASSERT_GT(plain[0].points.size(0), 0);
    for (uint64_t bytes : {uint64_t{64} << 10, uint64_t{64} << 20}) {
      io::ChunkCache::Stats cs;
      const auto cached = run(bytes, shuffle, 2, &cs);
      ASSERT_EQ(cached.size(), plain.size());
      for (size_t k = 0; k < plain.size(); ++k)
        expect_same_batch(plain[k], cached[k], "batch " + std::to_string(k) + ", cache " + std::to_string(bytes));
      EXPECT_LE(cs.bytes, bytes);
      if (bytes == (uint64_t{64} << 10)) {
        // Four chunks: two workers whose samples each span several chunks
        // can evict every chunk before its reuse, so hits depend on the
        // interleaving here (a CI run saw 0); evictions do not.
        EXPECT_GT(cs.evictions, 0u);
      } else {
        EXPECT_GT(cs.hits, 0u) << bytes;  // every chunk fits: later samples of a chunk hit
      }
    }
  }
  io::ChunkCache::Stats none;
  run(0, true, 1, &none);
  EXPECT_EQ(none.hits + none.misses, 0u);  // disabled: no cache at all
}

}  // namespace
}  // namespace sensvla::data

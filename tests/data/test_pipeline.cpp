// Split, statistics, transforms, the index cache and damaged recordings.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <map>
#include <set>

#include "core/norm_stats.h"
#include "data/dataset.h"
#include "data/index_cache.h"
#include "data/split.h"
#include "data/stats.h"
#include "data/transforms.h"
#include "data_test_util.h"
#include "test_util.h"

namespace sensvla::data {
namespace {

using testing::Fixture;

TEST(Split, DeterministicDisjointAndProportional) {
  std::vector<std::string> names;
  for (int i = 0; i < 10; ++i) names.push_back("seq_" + std::to_string(i));
  const auto a = split_sequences(names, 0.2, 0.3, 7);
  const auto b = split_sequences({names.rbegin(), names.rend()}, 0.2, 0.3, 7);  // order of listing does not matter
  EXPECT_EQ(a, b);
  std::map<Split, int> count;
  for (const auto& [n, s] : a) ++count[s];
  EXPECT_EQ(count[Split::Val], 2);
  EXPECT_EQ(count[Split::Test], 3);
  EXPECT_EQ(count[Split::Train], 5);
  EXPECT_EQ(a.size(), 10u);  // every sequence in exactly one split
  bool differs = false;
  for (int seed = 8; seed < 20 && !differs; ++seed) differs = split_sequences(names, 0.2, 0.3, seed) != a;
  EXPECT_TRUE(differs) << "the seed must matter";
  EXPECT_NE(testing::error_of([&] { split_sequences(names, 0.6, 0.5, 7); }).find("sum to at most 1"), std::string::npos);
}

// Stable: a sequence's split depends on its own name and the seed, so adding
// recordings moves only as many as the proportions require, and the test
// split of a dataset keeps its members when it grows by a few.
TEST(Split, TestSplitIsStableWhenTheDatasetGrows) {
  std::vector<std::string> names;
  for (int i = 0; i < 40; ++i) names.push_back("seq_" + std::to_string(i));
  const auto before = split_sequences(names, 0.2, 0.2, 3);
  names.push_back("seq_new");
  const auto after = split_sequences(names, 0.2, 0.2, 3);
  int moved = 0;
  for (const auto& [n, s] : before) moved += after.at(n) != s;
  EXPECT_LE(moved, 2) << "one more recording re-ranks at most the boundaries";
  // Repeated calls: identical.
  EXPECT_EQ(split_sequences(names, 0.2, 0.2, 3), after);
  // No test fraction: the old two-way split, nothing in test.
  for (const auto& [n, s] : split_sequences(names, 0.2, 0.0, 3)) EXPECT_NE(s, Split::Test) << n;
}

TEST(Split, HoldOutTheLastOfEveryGroupAndReadItBack) {
  const std::vector<GroupedSequence> sequences = {{"seq_00002_loading", "loading"}, {"seq_00000_loading", "loading"},
                                                  {"seq_00001_loading", "loading"}, {"seq_00000_driving", "driving"},
                                                  {"seq_00001_driving", "driving"}, {"seq_00000_other", "other"}};
  const SplitLists s = hold_out_last_per_group(sequences, 1);
  // Groups in order of first appearance, names sorted within each; a group
  // of one sequence goes to validation.
  EXPECT_EQ(s.train, (std::vector<std::string>{"seq_00000_loading", "seq_00001_loading", "seq_00000_driving"}));
  EXPECT_EQ(s.val, (std::vector<std::string>{"seq_00002_loading", "seq_00001_driving", "seq_00000_other"}));
  EXPECT_EQ(hold_out_last_per_group(sequences, 0).val.size(), 0u);
  EXPECT_EQ(hold_out_last_per_group(sequences, 5).train.size(), 0u);
  EXPECT_TRUE(s.test.empty());
  // With a test tail: the last of each group is test, the one before validation.
  const SplitLists t = hold_out_last_per_group(sequences, 1, 1);
  EXPECT_EQ(t.train, (std::vector<std::string>{"seq_00000_loading"}));
  EXPECT_EQ(t.val, (std::vector<std::string>{"seq_00001_loading", "seq_00000_driving"}));
  EXPECT_EQ(t.test, (std::vector<std::string>{"seq_00002_loading", "seq_00001_driving", "seq_00000_other"}));

  testing::TempDir dir;
  write_split_file(dir.file("split.json"), s);
  std::vector<std::string> names;
  for (const auto& q : sequences) names.push_back(q.name);
  const auto back = load_split_file(dir.file("split.json"), names);
  for (const auto& n : s.train) EXPECT_EQ(back.at(n), Split::Train) << n;
  for (const auto& n : s.val) EXPECT_EQ(back.at(n), Split::Val) << n;
  write_split_file(dir.file("split3.json"), t);
  const auto back3 = load_split_file(dir.file("split3.json"), names);
  for (const auto& n : t.test) EXPECT_EQ(back3.at(n), Split::Test) << n;
  for (const auto& n : t.val) EXPECT_EQ(back3.at(n), Split::Val) << n;
}

TEST(Split, FileMustListEverySequenceOnce) {
  testing::TempDir dir;
  testing::write_bytes(dir.file("s.json"), R"({"train": ["a"], "val": ["b"]})");
  const auto s = load_split_file(dir.file("s.json"), {"a", "b"});
  EXPECT_EQ(s.at("b"), Split::Val);
  testing::write_bytes(dir.file("t.json"), R"({"train": ["a", "b"], "val": ["b"]})");
  EXPECT_NE(testing::error_of([&] { load_split_file(dir.file("t.json"), {"a", "b"}); }).find("listed twice"),
            std::string::npos);
  testing::write_bytes(dir.file("u.json"), R"({"train": ["a"], "val": []})");
  EXPECT_NE(testing::error_of([&] { load_split_file(dir.file("u.json"), {"a", "b"}); }).find("'b' is in none of"),
            std::string::npos);
  // A file of a train/val run (no "test") still reads: its test split is empty.
  testing::write_bytes(dir.file("v.json"), R"({"train": ["a"], "val": [], "test": ["b"]})");
  EXPECT_EQ(load_split_file(dir.file("v.json"), {"a", "b"}).at("b"), Split::Test);
  testing::write_bytes(dir.file("w.json"), R"({"train": ["a"], "val": ["b"], "tset": []})");
  EXPECT_NE(testing::error_of([&] { load_split_file(dir.file("w.json"), {"a", "b"}); }).find("key 'tset': unknown key"),
            std::string::npos);
}

// A component that barely moves gets its physical resolution as std, not a
// near-zero std that would turn sensor noise into enormous z-scores.
TEST(Stats, StdIsFlooredAtThePhysicalResolution) {
  StatsAccumulator acc({"imu_cab_wz", "vx", "arm_rate", "imu_front_ax"});
  for (int i = 0; i < 100; ++i) {
    const float jitter = 1e-7f * static_cast<float>(i % 3);
    const float row[4] = {jitter, 2.0f + jitter, static_cast<float>(i % 2), 9.81f};
    acc.add(row, "test");
  }
  const ComponentStats s = acc.finish("test");
  EXPECT_DOUBLE_EQ(s.std[0], 0.01);   // rad/s
  EXPECT_DOUBLE_EQ(s.std[1], 0.05);   // m/s
  EXPECT_NEAR(s.std[2], 0.5, 1e-12);  // varies well above its floor: the sample std
  EXPECT_DOUBLE_EQ(s.std[3], 0.05);   // m/s^2
  for (const char* name : kStateNames) EXPECT_GT(std_floor(name), kMinStd) << name;
  for (const char* name : kActionNames) EXPECT_GT(std_floor(name), kMinStd) << name;
}

TEST(Stats, AccumulatorMatchesTwoPassReference) {
  std::vector<std::string> names = {"a", "b"};
  StatsAccumulator acc(names);
  std::vector<std::array<float, 2>> rows;
  for (int i = 0; i < 1001; ++i) rows.push_back({static_cast<float>(1e3 + std::sin(i)), static_cast<float>(i % 7)});
  for (const auto& r : rows) acc.add(r.data(), "test");
  const ComponentStats s = acc.finish("test");
  for (int c = 0; c < 2; ++c) {
    double mean = 0, var = 0;
    std::vector<double> v;
    for (const auto& r : rows) mean += r[c], v.push_back(r[c]);
    mean /= rows.size();
    for (const auto& r : rows) var += (r[c] - mean) * (r[c] - mean);
    std::sort(v.begin(), v.end());
    EXPECT_NEAR(s.mean[c], mean, 1e-9);
    EXPECT_NEAR(s.std[c], std::sqrt(var / rows.size()), 1e-9);
    EXPECT_EQ(s.min[c], v.front());
    EXPECT_EQ(s.max[c], v.back());
    EXPECT_NEAR(s.q01[c], v[10], 1e-9);  // 1001 values: q01 at exactly index 10
    EXPECT_NEAR(s.q99[c], v[990], 1e-9);
  }
  EXPECT_EQ(s.count, 1001);
  const float bad[2] = {1.f, NAN};
  EXPECT_NE(testing::error_of([&] { acc.add(bad, "file.mcap t0 5"); }).find("file.mcap t0 5: component 'b'"),
            std::string::npos);
  EXPECT_NE(testing::error_of([&] { StatsAccumulator(names).finish("x"); }).find("no training samples"),
            std::string::npos);
}

// A small dataset: 5 recordings with different speeds (so statistics tell the splits apart).
class DatasetTest : public ::testing::Test {
 protected:
  void SetUp() override {
    for (int i = 0; i < 5; ++i) {
      Fixture f;
      f.speed = 1.0 + i;
      f.duration_s = 4.4;  // 10 kept ticks each
      f.scenario = i % 2 ? "driving" : "loading";
      testing::write_fixture(dir_.file("seq_" + std::to_string(i) + ".mcap"), f);
    }
  }
  DatasetOptions options() const {
    DatasetOptions o;
    o.dir = dir_.path();
    o.quiet = true;
    return o;
  }
  testing::TempDir dir_;
};

TEST_F(DatasetTest, CountsSplitAndTaskGroups) {
  Dataset d(options());
  ASSERT_EQ(d.sequences().size(), 5u);
  const auto j = d.report();
  EXPECT_EQ(j["sequences"], 5);
  EXPECT_EQ(j["ticks"], 5 * 110);
  int64_t discarded = 0;
  for (const auto& [k, v] : j["discarded"].items()) discarded += v.get<int64_t>();
  const int64_t kept =
      j["samples"]["train"].get<int64_t>() + j["samples"]["val"].get<int64_t>() + j["samples"]["test"].get<int64_t>();
  EXPECT_EQ(kept + discarded, 550);
  EXPECT_EQ(kept, 50);
  EXPECT_EQ(j["samples"]["val"], 10);   // one of five sequences
  EXPECT_EQ(j["samples"]["test"], 10);  // another one
  EXPECT_EQ(j["sequences_by_split"]["train"], 3);
  EXPECT_EQ(j["sequences_by_split"]["val"], 1);
  EXPECT_EQ(j["sequences_by_split"]["test"], 1);
  const auto& loading = j["by_task_group"]["loading"];
  EXPECT_EQ(loading["train"].get<int>() + loading["val"].get<int>() + loading["test"].get<int>(), 30);
  std::set<std::string> train, val;
  for (const auto& r : d.samples(Split::Train)) train.insert(d.sequences()[r.sequence].name);
  for (const auto& r : d.samples(Split::Val)) val.insert(d.sequences()[r.sequence].name);
  for (const auto& n : val) EXPECT_FALSE(train.count(n)) << n << " is in both splits";
  std::set<std::string> test;
  for (const auto& r : d.samples(Split::Test)) test.insert(d.sequences()[r.sequence].name);
  EXPECT_EQ(test.size(), 1u);
  for (const auto& n : test) EXPECT_FALSE(train.count(n) || val.count(n)) << n << " is in two splits";
}

TEST_F(DatasetTest, StatisticsComeFromTheTrainingSplitOnly) {
  Dataset d(options());
  const NormStats stats = d.compute_stats();
  // vx of every state equals the recording's speed: the mean over training
  // sequences only must leave out the validation sequence's speed.
  double mean = 0;
  int n = 0;
  for (size_t i = 0; i < d.sequences().size(); ++i) {
    if (d.split_of(static_cast<int>(i)) != Split::Train) continue;
    mean += (1.0 + std::stoi(d.sequences()[i].name.substr(4))) * d.sequences()[i].kept.size();
    n += static_cast<int>(d.sequences()[i].kept.size());
  }
  EXPECT_NEAR(stats.state.mean[0], mean / n, 1e-6);
  EXPECT_EQ(stats.state.count, n);
  EXPECT_EQ(stats.action.count, n * 10);
  // Round trip through the file format and the z-score transforms.
  save_norm_stats(dir_.file("stats.json"), stats);
  const NormStats loaded = load_norm_stats(dir_.file("stats.json"));
  Sample s;
  s.state.fill(1.5f);
  s.history.assign(200, 2.f);
  s.history_keep.assign(10, 1);
  s.history_keep[3] = 0;
  std::fill_n(s.history.begin() + 60, 20, 0.f);
  s.actions.assign(60, 0.25f);
  Sample z = s;
  normalize_sample(z, loaded);
  EXPECT_NE(z.state[0], s.state[0]);
  EXPECT_EQ(z.history[60], 0.f);  // masked steps stay 0
  denormalize_sample(z, loaded);
  for (int k = 0; k < 20; ++k) EXPECT_NEAR(z.state[k], s.state[k], 1e-5);
  for (int k = 0; k < 200; ++k) EXPECT_NEAR(z.history[k], s.history[k], 1e-5);
  for (int k = 0; k < 60; ++k) EXPECT_NEAR(z.actions[k], s.actions[k], 1e-5);
  NormStats wrong = loaded;
  wrong.action.names.pop_back();
  EXPECT_NE(testing::error_of([&] { normalize_sample(z, wrong); }).find("expected 20 state and 6 action"), std::string::npos);
}

TEST_F(DatasetTest, CacheIsReusedAndInvalidatedByAChangedFile) {
  { Dataset d(options()); EXPECT_EQ(d.cache_hits(), 0); }
  const auto before = Dataset(options()).report();
  EXPECT_EQ(before["cache"]["hits"], 5);
  Fixture f;
  f.duration_s = 6.0;  // re-record one sequence: 150 ticks
  testing::write_fixture(dir_.file("seq_0.mcap"), f);
  Dataset d(options());
  EXPECT_EQ(d.cache_hits(), 4);
  EXPECT_EQ(d.report()["ticks"], 4 * 110 + 150);
  DatasetOptions changed = options();
  changed.config.camera_max_age_s = 0.05;  // sync parameters are part of the key
  EXPECT_EQ(Dataset(changed).cache_hits(), 0);
  EXPECT_EQ(Dataset(options()).cache_hits(), 0);  // the entries now hold the other config's index
  // A damaged cache entry is rebuilt, not an error.
  testing::write_bytes(cache_path(dir_.path(), "seq_1"), "{not json");
  EXPECT_EQ(Dataset(options()).cache_hits(), 4);
}

TEST_F(DatasetTest, TaskGroupFileIsTheFallback) {
  Fixture f;
  f.scenario = "";
  testing::write_fixture(dir_.file("seq_9.mcap"), f);
  testing::write_bytes(dir_.file("groups.json"), R"({"seq_9": "driving", "seq_0": "driving"})");
  DatasetOptions o = options();
  o.task_group_file = dir_.file("groups.json");
  Dataset d(o);
  for (const auto& s : d.sequences()) {
    if (s.name == "seq_9") {
      EXPECT_EQ(s.task_group, "driving");
    }
    if (s.name == "seq_0") {
      EXPECT_EQ(s.task_group, "loading");  // metadata wins
    }
  }
}

TEST(Damage, TruncatedTailKeepsEveryGoodSampleAndReportsIt) {
  testing::TempDir dir;
  Fixture f;
  f.duration_s = 8.0;
  f.writer.chunk_size = 64 << 10;  // many chunks, so a cut loses only the tail
  testing::write_fixture(dir.file("full.mcap"), f);
  const SequenceIndex full = index_recording(load_recording(dir.file("full.mcap")), DataConfig{});
  const std::string bytes = testing::read_bytes(dir.file("full.mcap"));
  testing::write_bytes(dir.file("cut.mcap"), bytes.substr(0, bytes.size() * 6 / 10));
  const Recording cut_r = load_recording(dir.file("cut.mcap"));
  const SequenceIndex cut = index_recording(cut_r, DataConfig{});
  EXPECT_FALSE(cut.problems.empty());
  ASSERT_GT(cut.kept.size(), 0u);
  EXPECT_LT(cut.kept.size(), full.kept.size());
  // Every kept sample of the cut file is a sample of the full one with the same values.
  for (size_t k = 0; k < cut.kept.size(); ++k) {
    const auto it = std::find(full.kept.begin(), full.kept.end(), cut.kept[k]);
    ASSERT_NE(it, full.kept.end());
    const size_t i = static_cast<size_t>(it - full.kept.begin());
    for (int c = 0; c < 20; ++c) EXPECT_EQ(cut.kept_state[k * 20 + c], full.kept_state[i * 20 + c]);
  }
  // And every full-file sample whose data lies well before the cut survives.
  const int64_t last_command = cut_r.command.stamps.back();
  for (int64_t t0 : full.kept)
    if (t0 + 2'200'000'000 < last_command) {
      EXPECT_TRUE(std::count(cut.kept.begin(), cut.kept.end(), t0)) << t0;
    }
}

TEST(Damage, CorruptChunkLosesOnlyItsTicks) {
  testing::TempDir dir;
  Fixture f;
  f.duration_s = 8.0;
  f.writer.chunk_size = 64 << 10;
  testing::write_fixture(dir.file("good.mcap"), f);
  const SequenceIndex good = index_recording(load_recording(dir.file("good.mcap")), DataConfig{});
  std::string bytes = testing::read_bytes(dir.file("good.mcap"));
  for (size_t k = bytes.size() / 2; k < bytes.size() / 2 + 64; ++k) bytes[k] = static_cast<char>(bytes[k] ^ 0x5a);
  testing::write_bytes(dir.file("bad.mcap"), bytes);
  const SequenceIndex bad = index_recording(load_recording(dir.file("bad.mcap")), DataConfig{});
  EXPECT_FALSE(bad.problems.empty());
  EXPECT_GT(bad.kept.size(), 0u);
  EXPECT_LT(bad.kept.size(), good.kept.size());
  for (int64_t t0 : bad.kept) EXPECT_TRUE(std::count(good.kept.begin(), good.kept.end(), t0));
}

TEST(Transforms, ResizeMatchesNaiveBilinearAndBlurKeepsConstants) {
  io::RgbImage img{8, 6, {}};
  for (int k = 0; k < 8 * 6 * 3; ++k) img.pixels.push_back(static_cast<uint8_t>((k * 37) % 251));
  const io::RgbImage half = resize_bilinear(img, 4, 3);
  // 2x down with centre alignment samples exactly between 2x2 blocks: their mean.
  for (int y = 0; y < 3; ++y)
    for (int x = 0; x < 4; ++x)
      for (int c = 0; c < 3; ++c) {
        auto px = [&](int yy, int xx) { return img.pixels[(yy * 8 + xx) * 3 + c]; };
        const double mean = (px(2 * y, 2 * x) + px(2 * y, 2 * x + 1) + px(2 * y + 1, 2 * x) + px(2 * y + 1, 2 * x + 1)) / 4.0;
        EXPECT_NEAR(half.pixels[(y * 4 + x) * 3 + c], mean, 0.51);
      }
  io::RgbImage flat{9, 9, std::vector<uint8_t>(9 * 9 * 3, 77)};
  gaussian_blur(flat, 1.5);
  for (uint8_t v : flat.pixels) EXPECT_EQ(v, 77);
  io::RgbImage dot{9, 9, std::vector<uint8_t>(9 * 9 * 3, 0)};
  dot.pixels[(4 * 9 + 4) * 3] = 255;
  gaussian_blur(dot, 1.0);
  EXPECT_LT(dot.pixels[(4 * 9 + 4) * 3], 255);
  EXPECT_GT(dot.pixels[(4 * 9 + 5) * 3], 0);
  EXPECT_EQ(dot.pixels[(4 * 9 + 5) * 3], dot.pixels[(5 * 9 + 4) * 3]);  // isotropic
}

TEST(Transforms, DropoutAndAblationMasks) {
  Sample s;
  s.history.assign(200, 1.f);
  s.history_keep.assign(10, 1);
  s.cameras[0] = {2, 2, std::vector<uint8_t>(12, 9)};
  s.cameras[1] = s.cameras[0];
  Rng rng(3);
  Sample a = s;
  drop_history_steps(a, 0.5, rng);
  int dropped = 0;
  for (int k = 0; k < 10; ++k) {
    dropped += !a.history_keep[k];
    EXPECT_EQ(a.history[k * 20], a.history_keep[k] ? 1.f : 0.f);
  }
  EXPECT_GT(dropped, 0);
  EXPECT_LT(dropped, 10);
  Sample b = s;
  drop_history(b, 1.0, rng);
  EXPECT_FALSE(b.history_present);
  Sample c = s;
  auto pipeline = make_pipeline({0, 0, 0, true, true, 0, 0, false}, nullptr);
  ASSERT_EQ(pipeline.size(), 2u);
  run_pipeline(pipeline, c, rng);
  EXPECT_FALSE(c.cameras_present);
  EXPECT_TRUE(c.cameras[0].pixels.empty());
  EXPECT_FALSE(c.history_present);
  EXPECT_NE(testing::error_of([] { make_pipeline(TransformOptions{}, nullptr); }).find("no statistics"),
            std::string::npos);
}

}  // namespace
}  // namespace sensvla::data

// BEV pretraining on simulated recordings (lidar/bev_pretrain_data.h):
// labelled samples per split, batches that do not depend on the worker
// count, and the encoder + head learning a seen scene well beyond the
// all-background predictor (whose IoUs are all 0) in eval mode after the
// precise-BatchNorm pass.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "core/config.h"
#include "data/dataset.h"
#include "lidar/bev_pretrain_data.h"
#include "sim/simulator.h"
#include "test_util.h"

namespace sensvla::lidar {
namespace {

class BevPretrainData_ : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new sensvla::testing::TempDir();
    sim::SimOptions o;
    o.scenario = "loading";
    o.duration_s = 7;
    o.seed = 21;
    o.faults = false;
    sim::simulate_dataset(o, dir_->path(), 2, 2);
  }
  static void TearDownTestSuite() { delete dir_; }

  static Config tiny() { return load_config(sensvla::testing::source_path("configs/tiny.toml")); }
  static data::Dataset dataset(const Config& c) {
    data::DatasetOptions o;
    o.dir = dir_->path();
    o.config = c.data;
    o.config.val_fraction = 0.5;  // one recording each
    o.quiet = true;
    o.use_cache = false;
    return data::Dataset(o);
  }
  static sensvla::testing::TempDir* dir_;
};
sensvla::testing::TempDir* BevPretrainData_::dir_ = nullptr;

TEST_F(BevPretrainData_, SamplesBatchesAndDeterminism) {
  const Config c = tiny();
  const data::Dataset ds = dataset(c);
  BevPretrainData data(ds, c.lidar, 0.2);
  const auto& train = data.samples(data::Split::Train);
  ASSERT_GT(train.size(), 20u);
  ASSERT_GT(data.samples(data::Split::Val).size(), 20u);
  EXPECT_EQ(data.unlabelled(data::Split::Train), 0);
  EXPECT_TRUE(data.without_ground_truth().empty());
  EXPECT_EQ(data.grid().width, 64);
  EXPECT_EQ(data.grid().height, 32);
  EXPECT_DOUBLE_EQ(data.grid().cell, 0.8);

  const auto order = data.epoch_order(7, 0);
  ASSERT_EQ(order.size(), train.size());
  EXPECT_EQ(data.epoch_order(7, 0)[3].t0, order[3].t0);
  EXPECT_NE(data.epoch_order(7, 1)[3].t0 + data.epoch_order(7, 1)[4].t0, order[3].t0 + order[4].t0);
  EXPECT_EQ(data.spread(data::Split::Val, 5).size(), 5u);
  const auto drawn = data.balanced_draw(5, 50);  // one task group here: uniform over the training samples
  ASSERT_EQ(drawn.size(), 50u);
  EXPECT_EQ(data.balanced_draw(5, 50)[7].t0, drawn[7].t0);
  for (const auto& k : drawn) EXPECT_EQ(ds.split_of(k.sequence), data::Split::Train);

  std::vector<std::vector<BevSampleKey>> plan = {{order[0], order[1], order[2]}, {order[3]}, {order[4], order[5]}};
  std::vector<BevBatch> one, three;
  {
    BevBatchStream s(data, plan, 1);
    while (auto b = s.next()) one.push_back(*b);
  }
  {
    BevBatchStream s(data, plan, 3, 1);
    while (auto b = s.next()) three.push_back(*b);
  }
  ASSERT_EQ(one.size(), 3u);
  ASSERT_EQ(three.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(one[i].batch_size, static_cast<int64_t>(plan[i].size()));
    EXPECT_TRUE(torch::equal(one[i].points, three[i].points));
    EXPECT_TRUE(torch::equal(one[i].batch_index, three[i].batch_index));
    EXPECT_TRUE(torch::equal(one[i].labels.cls, three[i].labels.cls));
    EXPECT_EQ(one[i].labels.occupancy.sizes(), (std::vector<int64_t>{one[i].batch_size, 32, 64}));
    EXPECT_TRUE(one[i].labels.valid.all().item<bool>());  // tiny's grid lies well inside the map
  }
  EXPECT_EQ(one[0].batch_index.max().item<int64_t>(), 2);
  EXPECT_GT(one[0].labels.occupancy.sum().item<double>(), 10);  // the pile and the dump target
}

TEST_F(BevPretrainData_, LearnsASeenSceneBeyondAllBackground) {
  torch::manual_seed(3);
  const Config c = tiny();
  const data::Dataset ds = dataset(c);
  BevPretrainData data(ds, c.lidar, 0.2);
  const auto keys = data.spread(data::Split::Train, 8);
  std::map<int, std::unique_ptr<data::BevSampleAssembler>> assemblers;
  std::vector<BevBatch> batches = {build_bev_batch(data, {keys.begin(), keys.begin() + 4}, &assemblers),
                                   build_bev_batch(data, {keys.begin() + 4, keys.end()}, &assemblers)};
  BevPretrainer trainer(c.lidar, data::kBevLabelClasses, 3e-3, 32);
  const auto& l0 = batches[0].labels;
  trainer.init_height_bias(l0.height.masked_select(l0.valid).mean().item<double>());
  double first = 0, last = 0;
  const int steps = 80;
  for (int i = 0; i < steps; ++i) {
    const BevBatch& b = batches[i % 2];
    const double loss = trainer.step(b.points, b.batch_index, b.batch_size, b.labels).total.item<double>();
    if (i < 2) first += loss / 2;
    if (i >= steps - 2) last += loss / 2;
  }
  EXPECT_LT(last, 0.5 * first);
  size_t fed = 0;
  trainer.recalibrate_batchnorm([&](torch::Tensor& points, torch::Tensor& index, int64_t& size) {
    if (fed == batches.size()) return false;
    const BevBatch& b = batches[fed++];
    points = b.points, index = b.batch_index, size = b.batch_size;
    return true;
  });
  BevMetrics metrics(data::kBevLabelClasses);
  for (const auto& b : batches) metrics.add(trainer.predict(b.points, b.batch_index, b.batch_size), b.labels);
  EXPECT_GT(metrics.occupancy_iou(), 0.5) << "eval mode, after the BatchNorm pass";
  EXPECT_GT(metrics.iou(1), 0.3) << "pile";
  EXPECT_LT(metrics.height_mae(), 0.5) << "m";
  EXPECT_GT(metrics.occupied_cells(), 0);
}

}  // namespace
}  // namespace sensvla::lidar

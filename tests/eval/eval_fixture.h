// The evaluation suites' shared data: four hand-built 4.2 s recordings
// (tests/data fixtures: loading, driving, loading, driving at 1.0, 1.5, 2.0
// and 2.5 m/s), seq_0 and seq_1 for training, seq_2 and seq_3 for test, the
// tiny config (batch 4) over a tiny random VLM, the training statistics,
// and the save options of a checkpoint trained at 64 x 48 (the fixtures'
// 16 x 12 views are below the ViT's 32-pixel minimum).
#pragma once

#include <filesystem>
#include <string>

#include "core/config.h"
#include "core/norm_stats.h"
#include "data/dataset.h"
#include "data_test_util.h"
#include "policy/checkpoint.h"
#include "policy_test_util.h"
#include "test_util.h"

namespace sensvla::eval::testing {

struct EvalFixture {
  std::string data, split;
  Config config;
  NormStats stats;
  policy::SaveOptions save;
};

inline EvalFixture write_eval_fixture(const std::string& root) {
  EvalFixture e;
  e.data = root + "/data";
  std::filesystem::create_directories(e.data);
  const char* groups[] = {"loading", "driving", "loading", "driving"};
  for (int i = 0; i < 4; ++i) {
    sensvla::testing::Fixture f;
    f.duration_s = 4.2;  // a dozen kept ticks each
    f.speed = 1.0 + 0.5 * i;
    f.scenario = groups[i];
    sensvla::testing::write_fixture(e.data + "/seq_" + std::to_string(i) + ".mcap", f);
  }
  e.split = root + "/split.json";
  sensvla::testing::write_bytes(e.split, R"({"train": ["seq_0", "seq_1"], "val": [], "test": ["seq_2", "seq_3"]})");
  e.config = policy::testing::tiny_config(policy::testing::write_tiny_vlm(root));
  e.config.train.batch_size = 4;
  data::DatasetOptions dopt;
  dopt.dir = e.data;
  dopt.config = e.config.data;
  dopt.split_file = e.split;
  dopt.quiet = true;
  e.stats = data::Dataset(dopt).compute_stats();
  e.save.extra = {{"trainer", {{"image_width", 64}, {"image_height", 48}}}};
  return e;
}

}  // namespace sensvla::eval::testing

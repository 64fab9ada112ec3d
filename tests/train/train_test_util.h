// Helpers shared by the trainer tests: the hand-built recordings and tiny
// VLM they train on, and comparisons of safetensors contents.
#pragma once

#include <algorithm>
#include <filesystem>
#include <map>
#include <string>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "core/safetensors.h"
#include "data_test_util.h"
#include "policy_test_util.h"
#include "test_util.h"

namespace sensvla::train::testing {

// Three 15-tick recordings under ROOT/data (seq_0, seq_2 loading, seq_1
// driving), ROOT/split.json (seq_0, seq_1 train; seq_2 val) and a tiny
// random VLM; returns the VLM directory.
inline std::string write_train_fixtures(const std::string& root) {
  const std::string data = root + "/data";
  std::filesystem::create_directories(data);
  for (int i = 0; i < 3; ++i) {
    sensvla::testing::Fixture f;
    f.duration_s = 4.6;  // 15 kept ticks each
    f.speed = 1.0 + i;
    f.scenario = i == 1 ? "driving" : "loading";
    sensvla::testing::write_fixture(data + "/seq_" + std::to_string(i) + ".mcap", f);
  }
  sensvla::testing::write_bytes(root + "/split.json", R"({"train": ["seq_0", "seq_1"], "val": ["seq_2"]})");
  return policy::testing::write_tiny_vlm(root);
}

// Every tensor of a safetensors file, copied.
inline std::map<std::string, torch::Tensor> tensors_of(const std::string& path) {
  auto f = SafetensorsFile::open(path);
  std::map<std::string, torch::Tensor> out;
  for (const auto& n : f->names()) out[n] = f->tensor(n).clone();
  return out;
}

// max |a - b| over all tensors, relative to max |a|; a name missing from b fails the test.
inline double relative_difference(const std::map<std::string, torch::Tensor>& a,
                                  const std::map<std::string, torch::Tensor>& b) {
  double diff = 0, scale = 0;
  for (const auto& [name, t] : a) {
    EXPECT_TRUE(b.count(name)) << name;
    if (!b.count(name)) continue;
    diff = std::max(diff, (t.to(torch::kFloat64) - b.at(name).to(torch::kFloat64)).abs().max().item<double>());
    scale = std::max(scale, t.abs().max().item<double>());
  }
  return diff / std::max(scale, 1e-30);
}

}  // namespace sensvla::train::testing

// Typed configs: the shipped files load, unknown keys are named with a
// suggestion, wrong types and bad values are named with the value and what
// was expected, overrides apply, and the JSON form round-trips.
#include <gtest/gtest.h>

#include <string>

#include <nlohmann/json.hpp>

#include "core/config.h"
#include "core/error.h"
#include "test_util.h"

namespace sensvla {
namespace {

std::string error_of(const std::string& toml, const std::vector<std::string>& overrides = {}) {
  try {
    parse_config(toml, "test.toml", overrides);
  } catch (const Error& e) {
    EXPECT_EQ(e.exit_code(), 2);
    std::string what = e.what();
    EXPECT_EQ(what.find('\n'), std::string::npos) << "one line: " << what;
    return what;
  }
  ADD_FAILURE() << "expected an error for:\n" << toml;
  return "";
}

}  // namespace

TEST(Config, ShippedConfigsLoadAndValidate) {
  Config big = load_config(testing::source_path("configs/sensvla-2b.toml"));
  EXPECT_EQ(big.name, "sensvla-2b");
  EXPECT_EQ(big.vlm.n_layers, 14);
  EXPECT_EQ(big.vlm.lora_layers, 8);
  EXPECT_EQ(big.bev.tokens, 32);
  EXPECT_EQ(big.expert.width, 384);
  EXPECT_EQ(big.expert.cross_sources, (std::vector<std::string>{"vlm", "bev", "both", "both"}));
  EXPECT_EQ(big.flow.solver, "midpoint");
  Config tiny = load_config(testing::source_path("configs/tiny.toml"));
  EXPECT_EQ(tiny.name, "tiny");
  EXPECT_EQ(tiny.lidar.grid_x(), 128);
  EXPECT_EQ(tiny.lidar.grid_y(), 64);
}

TEST(Config, DefaultsAreThePapers) {
  Config c = parse_config("", "empty.toml");
  EXPECT_EQ(c.data.chunk_length, 10);
  EXPECT_EQ(c.data.chunk_stride, 5);
  EXPECT_DOUBLE_EQ(c.flow.beta_a, 2.0);
  EXPECT_DOUBLE_EQ(c.flow.beta_b, 5.0);
  EXPECT_DOUBLE_EQ(c.train.lr_lora, 1e-6);
}

TEST(Config, UnknownKeySuggestsClosest) {
  EXPECT_EQ(error_of("[expert]\nwidht = 64\n"),
            "test.toml: key 'expert.widht': unknown key (did you mean 'expert.width'?)");
  EXPECT_EQ(error_of("[exprt]\nwidth = 64\n"), "test.toml: key 'exprt': unknown key (did you mean 'expert'?)");
  EXPECT_EQ(error_of("zzzzzzzz = 1\n"), "test.toml: key 'zzzzzzzz': unknown key");
}

TEST(Config, WrongTypeNamesKeyAndType) {
  EXPECT_EQ(error_of("[expert]\nwidth = \"wide\"\n"), "test.toml: key 'expert.width': expected an integer, found string");
  EXPECT_EQ(error_of("[expert]\nwidth = 64.5\n"),
            "test.toml: key 'expert.width': expected an integer, found floating-point");
  EXPECT_EQ(error_of("[flow]\nloss_weights = [1, 1, \"x\"]\n"),
            "test.toml: key 'flow.loss_weights[2]': expected a number, found string");
  EXPECT_EQ(error_of("expert = 3\n"), "test.toml: key 'expert': expected a table, found integer");
}

TEST(Config, BadValueNamesKeyValueAndExpectation) {
  EXPECT_EQ(error_of("[expert]\nwidth = 100\nheads = 8\n"),
            "test.toml: key 'expert.width' = 100: expected a positive multiple of expert.heads (8)");
  EXPECT_EQ(error_of("[expert]\ncross_sources = [\"vlm\", \"lidar\", \"both\", \"both\"]\n"),
            "test.toml: key 'expert.cross_sources' = \"lidar\": expected vlm, bev or both");
  EXPECT_EQ(error_of("[flow]\nsolver = \"rk4\"\n"), "test.toml: key 'flow.solver' = \"rk4\": expected euler or midpoint");
  EXPECT_EQ(error_of("[vlm]\nn_layers = 2\n"),
            "test.toml: key 'vlm.n_layers' = 2: expected at least 3 (DeepStack injects into layers 0-2)");
  EXPECT_EQ(error_of("[data]\nval_fraction = 1.5\n"), "test.toml: key 'data.val_fraction' = 1.5: expected a value in [0, 1)");
}

TEST(Config, SyntaxErrorGivesLineAndColumn) {
  std::string what = error_of("name = \"x\"\n[expert\nwidth = 3\n");
  EXPECT_EQ(what.rfind("test.toml:2:", 0), 0u) << what;
  EXPECT_NE(what.find("invalid TOML"), std::string::npos) << what;
}

TEST(Config, OverridesApplyAndAreChecked) {
  Config c = parse_config("[expert]\nwidth = 64\nheads = 4\n", "t.toml", {"expert.width=128", "flow.solver=\"euler\""});
  EXPECT_EQ(c.expert.width, 128);
  EXPECT_EQ(c.flow.solver, "euler");
  EXPECT_EQ(error_of("", {"expert.widht=3"}),
            "override 'expert.widht=3': key 'expert.widht': unknown key (did you mean 'expert.width'?)");
  EXPECT_EQ(error_of("", {"expert.width"}), "override 'expert.width': expected key=value");
}

TEST(Config, JsonRoundTripIsStrict) {
  Config tiny = load_config(testing::source_path("configs/tiny.toml"));
  std::string json = config_to_json(tiny);
  Config back = config_from_json(json, "state.json");
  EXPECT_EQ(config_to_json(back), json);
  EXPECT_EQ(back.expert.width, 64);
  try {
    config_from_json(R"({"expert": {"width": 64, "hedas": 4}})", "state.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "state.json: key 'expert.hedas': unknown key (did you mean 'expert.heads'?)");
  }
}

// Keys of older runs: a retired key names its replacement; a checkpoint
// saved before the test split existed had none, so it reads test_fraction 0.
TEST(Config, RetiredKeysAndCheckpointsOfOlderRuns) {
  EXPECT_EQ(error_of("[train]\nlora_freeze_epochs = 1\n"),
            "test.toml: key 'train.lora_freeze_epochs': retired; LoRA's freeze is now train.lora_freeze_share, a "
            "share of the optimizer steps (1 epoch of 30 = 0.0333), so retrain or set that key instead");
  EXPECT_NEAR(Config{}.train.lora_freeze_share, 1.0 / 30.0, 1e-15);
  EXPECT_DOUBLE_EQ(Config{}.data.test_fraction, 0.2);
  EXPECT_DOUBLE_EQ(config_from_json(R"({"data": {"val_fraction": 0.2}})", "state.json").data.test_fraction, 0.0);
  EXPECT_DOUBLE_EQ(config_from_json(config_to_json(Config{}), "state.json").data.test_fraction, 0.2);
  EXPECT_NE(error_of("[data]\nval_fraction = 0.5\ntest_fraction = 0.5\n").find("leaves a training split"),
            std::string::npos);
}

TEST(Config, DifferenceNamesTheFirstKeyAndBothSides) {
  Config a;
  a.train.lr_expert = 0.001;
  Config b = a;
  EXPECT_EQ(config_difference(a, b, "checkpoint", "now"), "");
  b.train.lr_expert = 0.5;
  b.lidar.x_max = 41.5;
  // In the document's (sorted) key order: lidar before train.
  EXPECT_EQ(config_difference(a, b, "checkpoint", "now").rfind("lidar.x_max: checkpoint ", 0), 0u)
      << config_difference(a, b, "checkpoint", "now");
  b.lidar = a.lidar;
  EXPECT_EQ(config_difference(a, b, "checkpoint", "now"), "train.lr_expert: checkpoint 0.001, now 0.5");
  const nlohmann::json x = {{"steps", 40}, {"nested", {{"k", 1}}}}, y = {{"steps", 40}, {"nested", {{"k", 2}}}};
  EXPECT_EQ(json_difference(x, y, "a", "b"), "nested.k: a 1, b 2");
  EXPECT_EQ(json_difference(x, {{"steps", 40}}, "a", "b"), "nested: a {\"k\":1}, b absent");
  EXPECT_EQ(json_difference({{"steps", 40}}, x, "a", "b"), "nested: a absent, b {\"k\":1}");
}

TEST(Config, ClosestMatch) {
  EXPECT_EQ(closest_match("widht", {"width", "heads", "dropout"}), "width");
  EXPECT_EQ(closest_match("qqqqqq", {"width", "heads"}), "");
}

}  // namespace sensvla

// Normalisation statistics: JSON round trip, loud failures on missing,
// mis-sized or non-finite entries, and normalise/denormalise as inverses.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/norm_stats.h"
#include "test_util.h"

namespace sensvla {
namespace {

using sensvla::testing::error_of;

ComponentStats make_component(const char* const* names, int n, double scale) {
  ComponentStats c;
  for (int i = 0; i < n; ++i) {
    c.names.push_back(names[i]);
    c.mean.push_back(scale * i);
    c.std.push_back(0.5 + i);
    c.min.push_back(-10.0 * (i + 1));
    c.max.push_back(10.0 * (i + 1));
    c.q01.push_back(-9.0 * (i + 1));
    c.q99.push_back(9.0 * (i + 1));
  }
  c.count = 1234;
  return c;
}

NormStats make_stats() {
  return {make_component(kStateNames.data(), kStateDim, 0.1), make_component(kActionNames.data(), kActionDim, -0.2)};
}

TEST(NormStats, JsonAndFileRoundTrip) {
  sensvla::testing::TempDir dir;
  auto stats = make_stats();
  std::string path = dir.path() + "/norm_stats.json";
  save_norm_stats(path, stats);
  auto back = load_norm_stats(path);
  EXPECT_EQ(back.state.names, stats.state.names);
  EXPECT_EQ(back.state.mean, stats.state.mean);
  EXPECT_EQ(back.action.std, stats.action.std);
  EXPECT_EQ(back.action.q99, stats.action.q99);
  EXPECT_EQ(back.action.count, 1234);
}

TEST(NormStats, BadEntriesNameFileAndKey) {
  auto j = norm_stats_to_json(make_stats());
  auto bad = j;
  bad["action"]["std"].erase(bad["action"]["std"].begin());
  EXPECT_NE(error_of([&] { norm_stats_from_json(bad, "ckpt/stats.json"); })
                .find("ckpt/stats.json: action: 'std' must be an array of 6 numbers, found 5 entries"),
            std::string::npos);
  bad = j;
  bad["state"]["mean"][3] = nullptr;  // how a NaN is written by most JSON libraries
  EXPECT_NE(error_of([&] { norm_stats_from_json(bad, "s.json"); }).find("'mean[3]' must be a finite number"),
            std::string::npos);
  bad = j;
  bad.erase("state");
  EXPECT_NE(error_of([&] { norm_stats_from_json(bad, "s.json"); }).find("missing object 'state'"), std::string::npos);
  bad = j;
  bad["action"]["names"][1] = "articulation";
  EXPECT_NE(error_of([&] { norm_stats_from_json(bad, "s.json"); }).find("expected 'steer'"), std::string::npos);
  bad = j;
  bad["action"].erase("q01");
  EXPECT_NE(error_of([&] { norm_stats_from_json(bad, "s.json"); }).find("missing key 'q01'"), std::string::npos);
  bad = j;
  bad["action"]["count"] = 0;
  EXPECT_THROW(norm_stats_from_json(bad, "s.json"), Error);
}

TEST(NormStats, MissingFileAndBadJsonAreBadInput) {
  sensvla::testing::TempDir dir;
  auto e = error_of([&] { load_norm_stats(dir.path() + "/none.json"); });
  EXPECT_NE(e.find("none.json"), std::string::npos);
  sensvla::testing::write_bytes(dir.path() + "/bad.json", "{\"state\": [1,");
  e = error_of([&] { load_norm_stats(dir.path() + "/bad.json"); });
  EXPECT_NE(e.find("bad.json: not valid JSON at byte"), std::string::npos) << e;
}

TEST(NormStats, NormalizeDenormalizeAreInverses) {
  auto stats = make_stats();
  std::vector<float> values(3 * kActionDim);
  for (size_t i = 0; i < values.size(); ++i) values[i] = 0.37f * float(i) - 2.0f;
  auto original = values;
  normalize(stats.action, values.data(), 3);
  // Component 1 of row 0: (x - mean) / std by hand.
  EXPECT_NEAR(values[1], (original[1] - stats.action.mean[1]) / stats.action.std[1], 1e-6);
  denormalize(stats.action, values.data(), 3);
  for (size_t i = 0; i < values.size(); ++i) EXPECT_NEAR(values[i], original[i], 1e-5);
}

TEST(NormStats, ZeroStdIsClampedNotInfinite) {
  auto stats = make_stats();
  stats.state.std[4] = 0.0;
  std::vector<float> values(kStateDim, 1.0f);
  normalize(stats.state, values.data(), 1);
  for (float v : values) EXPECT_TRUE(std::isfinite(v));
}

}  // namespace
}  // namespace sensvla

// Frozen-encoder BEV cache: exact round trip, only missing samples are
// encoded, the encoder hash separates entries, corrupt or foreign entries
// are one-line errors naming the file.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <filesystem>

#include "lidar/bev_cache.h"
#include "test_util.h"

namespace sensvla::lidar {
namespace {

using sensvla::testing::error_of;
using sensvla::testing::TempDir;

const BevShape kShape{6, 4, 5, 2};
const std::string kHash(64, 'a');

TEST(BevCache, RoundTripIsExactAndMissesAreNone) {
  TempDir dir;
  BevCache cache(dir.path(), kHash, kShape);
  EXPECT_FALSE(cache.get("seq_0/17").has_value());
  auto bev = torch::randn({6, 4, 5});
  cache.put("seq_0/17", bev);
  auto back = cache.get("seq_0/17");
  ASSERT_TRUE(back.has_value());
  EXPECT_TRUE(torch::equal(*back, bev));
  EXPECT_FALSE(cache.get("seq_0/18").has_value());
}

TEST(BevCache, GetOrComputeEncodesOnlyMissingSamples) {
  TempDir dir;
  BevCache cache(dir.path(), kHash, kShape);
  std::vector<std::string> ids = {"a", "b", "c"};
  cache.put("b", torch::full({6, 4, 5}, 2.0f));
  std::vector<int64_t> asked;
  auto encode = [&](const std::vector<int64_t>& missing) {
    asked = missing;
    auto out = torch::empty({static_cast<int64_t>(missing.size()), 6, 4, 5});
    for (size_t j = 0; j < missing.size(); ++j) out[j].fill_(static_cast<float>(10 + missing[j]));
    return out;
  };
  auto maps = cache.get_or_compute(ids, encode);
  EXPECT_EQ(asked, (std::vector<int64_t>{0, 2}));
  EXPECT_EQ(maps.sizes(), (std::vector<int64_t>{3, 6, 4, 5}));
  EXPECT_EQ(maps[0][0][0][0].item<float>(), 10.0f);
  EXPECT_EQ(maps[1][0][0][0].item<float>(), 2.0f);
  EXPECT_EQ(maps[2][0][0][0].item<float>(), 12.0f);
  asked.clear();
  auto again = cache.get_or_compute(ids, encode);
  EXPECT_TRUE(asked.empty());
  EXPECT_TRUE(torch::equal(again, maps));
  EXPECT_EQ(cache.hits(), 4);
  EXPECT_EQ(cache.misses(), 2);
}

TEST(BevCache, OtherEncoderWeightsMiss) {
  TempDir dir;
  BevCache(dir.path(), kHash, kShape).put("a", torch::zeros({6, 4, 5}));
  EXPECT_FALSE(BevCache(dir.path(), std::string(64, 'b'), kShape).get("a").has_value());
}

TEST(BevCache, BadEntriesAreErrorsNamingTheFile) {
  TempDir dir;
  BevCache cache(dir.path(), kHash, kShape);
  cache.put("a", torch::zeros({6, 4, 5}));
  std::string path = cache.path_of("a");
  // An entry of another sample under this name (a hash-prefix collision).
  std::filesystem::copy_file(path, cache.path_of("z"));
  std::string foreign = error_of([&] { cache.get("z"); });
  EXPECT_NE(foreign.find(cache.path_of("z")), std::string::npos) << foreign;
  EXPECT_NE(foreign.find("for sample 'a'"), std::string::npos) << foreign;
  // A map of the wrong shape.
  BevCache(dir.path(), kHash, BevShape{6, 4, 4, 2}).put("w", torch::zeros({6, 4, 4}));
  EXPECT_NE(error_of([&] { cache.get("w"); }).find("expected float32 [6, 4, 5]"), std::string::npos);
  // A truncated file.
  auto bytes = sensvla::testing::read_bytes(path);
  sensvla::testing::write_bytes(path, bytes.substr(0, bytes.size() / 2));
  std::string corrupt = error_of([&] { cache.get("a"); });
  EXPECT_NE(corrupt.find(path), std::string::npos) << corrupt;
}

}  // namespace
}  // namespace sensvla::lidar

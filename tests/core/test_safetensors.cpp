// safetensors: round trips for every dtype, sharded checkpoints, partial
// loading that pages in only what is asked for, and one crafted bad file per
// validation rule with the message it must produce.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "core/error.h"
#include "core/safetensors.h"
#include "test_util.h"

namespace sensvla {
namespace {

using testing::TempDir;

// A file with a hand-written header and `data_size` zero bytes of data.
std::string craft(const std::string& header, size_t data_size, int64_t declared_length = -1) {
  uint64_t n = declared_length >= 0 ? static_cast<uint64_t>(declared_length) : header.size();
  std::string bytes(8, '\0');
  for (int i = 0; i < 8; ++i) bytes[i] = static_cast<char>((n >> (8 * i)) & 0xff);
  return bytes + header + std::string(data_size, '\0');
}

std::string open_error(const std::string& bytes) {
  TempDir dir;
  std::string path = dir.file("bad.safetensors");
  testing::write_bytes(path, bytes);
  try {
    SafetensorsFile::open(path);
  } catch (const Error& e) {
    EXPECT_EQ(e.exit_code(), 2);
    std::string what = e.what();
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    EXPECT_EQ(what.rfind(path + ": safetensors: ", 0), 0u) << what;
    return what.substr(path.size() + 15);
  }
  ADD_FAILURE() << "file was accepted";
  return "";
}

}  // namespace

TEST(Safetensors, RoundTripEveryDtype) {
  TempDir dir;
  std::vector<NamedTensor> tensors;
  auto base = torch::arange(-12, 12, torch::kFloat64).reshape({2, 3, 4});
  for (auto type : {torch::kFloat64, torch::kFloat32, torch::kFloat16, torch::kBFloat16, torch::kInt64,
                    torch::kInt32, torch::kInt16, torch::kInt8, torch::kUInt8, torch::kBool}) {
    auto t = type == torch::kUInt8 ? (base + 12).to(type) : base.to(type);
    tensors.push_back({std::string("t_") + c10::toString(type), t});
  }
  tensors.push_back({"scalar", torch::tensor(3.5f).reshape({})});
  tensors.push_back({"empty", torch::zeros({0, 5})});
  // An odd-sized tensor first in the input must not misalign the others.
  tensors.insert(tensors.begin(), {"odd_bytes", torch::ones({3}, torch::kUInt8)});
  std::string path = dir.file("all.safetensors");
  save_safetensors(path, tensors, {{"format", "pt"}, {"note", "round trip"}});

  auto file = SafetensorsFile::open(path);
  EXPECT_EQ(file->metadata().at("note"), "round trip");
  EXPECT_EQ(file->header().data_offset % 8, 0u);
  for (const auto& [name, expected] : tensors) {
    auto got = file->tensor(name);
    EXPECT_EQ(got.scalar_type(), expected.scalar_type()) << name;
    EXPECT_EQ(got.sizes(), expected.sizes()) << name;
    EXPECT_TRUE(torch::equal(got, expected)) << name;
    if (got.numel() > 0) {
      EXPECT_EQ(reinterpret_cast<uintptr_t>(got.data_ptr()) % got.element_size(), 0u) << name << " aligned";
    }
  }
}

TEST(Safetensors, ViewsAreZeroCopyAndWritesDoNotReachTheFile) {
  TempDir dir;
  std::string path = dir.file("w.safetensors");
  save_safetensors(path, {{"w", torch::arange(16, torch::kFloat32)}});
  std::string before = testing::read_bytes(path);
  auto file = SafetensorsFile::open(path);
  auto w = file->tensor("w");
  const auto* mapped = file->bytes(*file->header().find("w"));
  EXPECT_EQ(static_cast<const void*>(w.data_ptr()), static_cast<const void*>(mapped)) << "view, not a copy";
  w.mul_(2);
  EXPECT_EQ(testing::read_bytes(path), before);
}

TEST(Safetensors, TensorKeepsMappingAlive) {
  TempDir dir;
  std::string path = dir.file("k.safetensors");
  save_safetensors(path, {{"k", torch::full({1000}, 7.0)}});
  torch::Tensor k;
  {
    auto file = SafetensorsFile::open(path);
    k = file->tensor("k");
  }
  EXPECT_DOUBLE_EQ(k.sum().item<double>(), 7000.0);
}

TEST(Safetensors, ShardedIndexLoadsOnlyNeededShards) {
  TempDir dir;
  save_safetensors(dir.file("model-00001-of-00002.safetensors"), {{"a", torch::ones({4})}, {"b", torch::zeros({2})}});
  save_safetensors(dir.file("model-00002-of-00002.safetensors"), {{"c", torch::full({3}, 2.0)}});
  nlohmann::json index = {{"metadata", {{"total_size", 36}}},
                          {"weight_map",
                           {{"a", "model-00001-of-00002.safetensors"},
                            {"b", "model-00001-of-00002.safetensors"},
                            {"c", "model-00002-of-00002.safetensors"}}}};
  testing::write_bytes(dir.file("model.safetensors.index.json"), index.dump());

  auto ckpt = Checkpoint::open(dir.path());
  EXPECT_TRUE(ckpt.sharded());
  EXPECT_EQ(ckpt.names(), (std::vector<std::string>{"a", "b", "c"}));
  EXPECT_EQ(ckpt.opened_files(), 0u);
  EXPECT_TRUE(torch::equal(ckpt.tensor("c"), torch::full({3}, 2.0)));
  EXPECT_EQ(ckpt.opened_files(), 1u);
  EXPECT_TRUE(torch::equal(ckpt.tensor("a"), torch::ones({4})));
  EXPECT_EQ(ckpt.opened_files(), 2u);
  EXPECT_FALSE(ckpt.maybe_tensor("lm_head.weight").has_value());
}

TEST(Safetensors, ShardedIndexErrorsNameIndexAndShard) {
  TempDir dir;
  save_safetensors(dir.file("s1.safetensors"), {{"a", torch::ones({4})}});
  testing::write_bytes(dir.file("model.safetensors.index.json"),
                       R"({"weight_map": {"a": "s1.safetensors", "ghost": "s1.safetensors", "x": "missing.safetensors"}})");
  auto ckpt = Checkpoint::open(dir.path());
  try {
    ckpt.tensor("a");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("places tensor 'ghost' here but the shard does not hold it"), std::string::npos)
        << e.what();
  }
  try {
    ckpt.tensor("x");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("missing.safetensors' (holding 'x') does not exist"), std::string::npos)
        << e.what();
  }
  testing::write_bytes(dir.file("model.safetensors.index.json"), R"({"weight_map": ["a"]})");
  EXPECT_THROW(Checkpoint::open(dir.path()), Error);
}

TEST(Safetensors, PartialLoadPagesInOnlyRequestedTensors) {
  TempDir dir;
  std::string path = dir.file("big.safetensors");
  constexpr int64_t kFloats = 4 << 20;  // 16 MiB per tensor
  save_safetensors(path, {{"layer0", torch::ones({kFloats})}, {"layer1", torch::ones({kFloats})},
                          {"layer2", torch::ones({kFloats})}});
  auto file = SafetensorsFile::open(path);
  size_t before = file->mapping().resident_bytes();
  EXPECT_LT(before, 1u << 20) << "opening reads only the header";
  auto t = file->tensor("layer1");
  EXPECT_DOUBLE_EQ(t.sum().item<double>(), static_cast<double>(kFloats));
  size_t after = file->mapping().resident_bytes();
  const size_t tensor_bytes = kFloats * 4;
  EXPECT_GE(after, tensor_bytes);
  EXPECT_LT(after, tensor_bytes + (2u << 20)) << "the other two tensors (32 MiB) stay on disk";
}

TEST(Safetensors, WriterIsAtomic) {
  TempDir dir;
  std::string path = dir.file("m.safetensors");
  save_safetensors(path, {{"a", torch::ones({2})}});
  std::string before = testing::read_bytes(path);
  // A complex tensor cannot be stored: the writer fails before replacing.
  EXPECT_THROW(save_safetensors(path, {{"a", torch::ones({2})}, {"z", torch::ones({2}, torch::kComplexFloat)}}), Error);
  EXPECT_EQ(testing::read_bytes(path), before);
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir.path()), {}), 1);
}

// ---------------------------------------------------------------- validation rules

TEST(SafetensorsValidation, TruncatedLength) {
  EXPECT_EQ(open_error(std::string("\x10\x00\x00", 3)), "file has 3 bytes, expected at least 8 for the header length");
}

TEST(SafetensorsValidation, HeaderLongerThanFile) {
  EXPECT_EQ(open_error(craft("{}", 0, 1000)),
            "header length 1000 runs past the end of the file (2 bytes after the length)");
}

TEST(SafetensorsValidation, HeaderLengthOverLimit) {
  EXPECT_EQ(open_error(craft("{}", 0, 1LL << 40)), "header length 1099511627776 exceeds the limit of 100000000");
}

TEST(SafetensorsValidation, NumberOutOfRange) {
  // Found by fuzz_safetensors_header: a literal beyond double range.
  EXPECT_EQ(open_error(craft("1e999", 0)), "header JSON invalid: number overflow parsing '1e999'");
}

TEST(SafetensorsValidation, TruncatedHeaderJson) {
  std::string what = open_error(craft(R"({"a": {"dtype": "F32", "shape": [1], "data_off)", 0));
  EXPECT_EQ(what.rfind("header JSON invalid at header byte", 0), 0u) << what;
}

TEST(SafetensorsValidation, OverlappingOffsets) {
  EXPECT_EQ(open_error(craft(R"({"a": {"dtype": "F32", "shape": [2], "data_offsets": [0, 8]},
                                 "b": {"dtype": "F32", "shape": [2], "data_offsets": [4, 12]}})",
                             12)),
            "tensor 'b': data_offsets [4, 12] overlap tensor 'a' ending at 8");
}

TEST(SafetensorsValidation, GapBetweenTensors) {
  EXPECT_EQ(open_error(craft(R"({"a": {"dtype": "F32", "shape": [1], "data_offsets": [0, 4]},
                                 "b": {"dtype": "F32", "shape": [1], "data_offsets": [8, 12]}})",
                             12)),
            "tensor 'b': data_offsets begin 8 leaves a gap (expected 4)");
}

TEST(SafetensorsValidation, WrongByteLength) {
  EXPECT_EQ(open_error(craft(R"({"a": {"dtype": "F32", "shape": [2, 3], "data_offsets": [0, 20]}})", 20)),
            "tensor 'a': F32 shape [2,3] needs 24 bytes but data_offsets span 20");
}

TEST(SafetensorsValidation, OffsetsPastDataSection) {
  EXPECT_EQ(open_error(craft(R"({"a": {"dtype": "U8", "shape": [16], "data_offsets": [0, 16]}})", 10)),
            "tensor 'a': data_offsets end 16 is past the data section of 10 bytes");
}

TEST(SafetensorsValidation, TrailingBytes) {
  EXPECT_EQ(open_error(craft(R"({"a": {"dtype": "U8", "shape": [4], "data_offsets": [0, 4]}})", 6)),
            "data section has 6 bytes but the tensors cover 4 (trailing bytes)");
}

TEST(SafetensorsValidation, UnknownDtype) {
  EXPECT_EQ(open_error(craft(R"({"a": {"dtype": "F8_E4M3", "shape": [4], "data_offsets": [0, 4]}})", 4)),
            "tensor 'a': unknown dtype \"F8_E4M3\" (expected F64, F32, F16, BF16, I64, I32, I16, I8, U8 or BOOL)");
}

TEST(SafetensorsValidation, NonUtf8Name) {
  std::string what = open_error(craft("{\"a\xff\": {\"dtype\": \"U8\", \"shape\": [1], \"data_offsets\": [0, 1]}}", 1));
  EXPECT_EQ(what.rfind("header JSON invalid at header byte", 0), 0u) << what;
  EXPECT_NE(what.find("UTF-8"), std::string::npos) << what;
}

TEST(SafetensorsValidation, DuplicateName) {
  EXPECT_EQ(open_error(craft(R"({"a": {"dtype": "U8", "shape": [1], "data_offsets": [0, 1]},
                                 "a": {"dtype": "U8", "shape": [1], "data_offsets": [1, 2]}})",
                             2)),
            "duplicate tensor name 'a' in header");
}

TEST(SafetensorsValidation, BadShapeAndOffsetsAndMetadata) {
  EXPECT_EQ(open_error(craft(R"({"a": {"dtype": "U8", "shape": [-1], "data_offsets": [0, 1]}})", 1)),
            "tensor 'a': shape entries must be non-negative integers, found -1");
  EXPECT_EQ(open_error(craft(R"({"a": {"dtype": "U8", "shape": [1], "data_offsets": [1, 0]}})", 1)),
            "tensor 'a': data_offsets begin 1 > end 0");
  EXPECT_EQ(open_error(craft(R"({"__metadata__": {"k": 3}})", 0)), "__metadata__ key 'k': expected a string, found 3");
  EXPECT_EQ(open_error(craft("[1, 2]", 0)), "header must be a JSON object, found array");
  EXPECT_EQ(open_error(craft(R"({"a": {"dtype": "U8", "shape": [1], "data_offsets": [0, 1], "x": 1}})", 1)),
            "tensor 'a': unexpected field 'x' (expected dtype, shape, data_offsets)");
}

}  // namespace sensvla

// Parity with the official Python `safetensors` library (label `interop`),
// run from the pinned environment through scripts/reference/safetensors_ref.py:
//  (a) files save_safetensors writes (every dtype we write, scalars, empty
//      and zero-width tensors, non-contiguous input, a multi-page tensor,
//      metadata with unicode and escapes, no metadata at all) load in
//      safetensors.torch with the same dtype name, shape, bytes and values;
//  (b) files safetensors.torch and safetensors.numpy write (every dtype they
//      write that we read, scalars, empty tensors, metadata) load in
//      SafetensorsFile and Checkpoint with the same dtype, shape, bytes and
//      values; the dtypes we do not read (U16, U32, U64, F8_*) are refused
//      with a one-line error naming the file, the tensor and the dtype.
// Both sides describe a tensor the same way (safetensors_ref.py's head
// comment): dtype name, shape, raw bytes as hex, values as float64 / int64 /
// bool, NaN and infinities as strings. Skipped without the environment.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "core/safetensors.h"
#include "test_util.h"

namespace sensvla {
namespace {

using nlohmann::json;
using sensvla::testing::reference_python;
using sensvla::testing::run_reference;
using sensvla::testing::TempDir;

#define REQUIRE_PYTHON() \
  if (reference_python().empty()) GTEST_SKIP() << "no pinned Python environment (run scripts/setup.sh)"

json plain_float(double x) {
  if (std::isnan(x)) return "nan";
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  return x;
}

// The description safetensors_ref.py gives of a tensor.
json describe(const torch::Tensor& tensor) {
  torch::Tensor flat = tensor.detach().cpu().contiguous().reshape({-1});
  static const char* digits = "0123456789abcdef";
  std::string hex;
  const auto* bytes = static_cast<const uint8_t*>(flat.data_ptr());
  for (int64_t i = 0, n = flat.numel() * flat.element_size(); i < n; ++i) {
    hex += digits[bytes[i] >> 4];
    hex += digits[bytes[i] & 15];
  }
  json values = json::array();
  if (flat.is_floating_point()) {
    torch::Tensor d = flat.to(torch::kFloat64);
    for (int64_t i = 0; i < d.numel(); ++i) values.push_back(plain_float(d.data_ptr<double>()[i]));
  } else if (flat.scalar_type() == torch::kBool) {
    for (int64_t i = 0; i < flat.numel(); ++i) values.push_back(flat.data_ptr<bool>()[i]);
  } else {
    torch::Tensor l = flat.to(torch::kInt64);
    for (int64_t i = 0; i < l.numel(); ++i) values.push_back(l.data_ptr<int64_t>()[i]);
  }
  return {{"dtype", dtype_name(from_scalar_type(tensor.scalar_type()))},
          {"shape", tensor.sizes().vec()},
          {"hex", hex},
          {"values", values}};
}

void expect_same(const json& ours, const json& theirs, const std::string& where) {
  if (ours == theirs) return;
  ADD_FAILURE() << where << ": differs: " << json::diff(theirs, ours).dump().substr(0, 600);
}

json run_json(const std::string& args) {
  auto res = run_reference(args);
  EXPECT_EQ(res.exit_code, 0) << res.err;
  if (res.exit_code != 0) return json();
  return json::parse(res.out);
}

// ------------------------------------------------------------ ours -> Python

// Values that every float format must carry through unchanged (when it can
// represent them): signed zeros, infinities, NaN, the F16 maximum, values in
// F16's subnormal range.
void put_specials(torch::Tensor t) {
  const double specials[] = {0.0, -0.0, 1.0, -2.5, INFINITY, -INFINITY, NAN, 65504.0, 1e-7, -3.0e-5};
  torch::Tensor flat = t.view({-1});
  for (int64_t i = 0; i < 10 && i < flat.numel(); ++i) flat[i] = specials[i];
}

std::vector<NamedTensor> every_dtype_we_write() {
  torch::manual_seed(36);
  std::vector<NamedTensor> out;
  const torch::ScalarType types[] = {torch::kFloat64, torch::kFloat32, torch::kFloat16, torch::kBFloat16,
                                     torch::kInt64,   torch::kInt32,   torch::kInt16,   torch::kInt8,
                                     torch::kUInt8,   torch::kBool};
  for (torch::ScalarType type : types) {
    std::string key = dtype_name(from_scalar_type(type));
    torch::Tensor main;
    if (c10::isFloatingType(type)) {
      main = torch::randn({4, 3, 5}, torch::kFloat64).to(type);
      put_specials(main);
    } else if (type == torch::kBool) {
      main = torch::rand({4, 3, 5}) > 0.5;
    } else {
      main = torch::randint(-100000, 100000, {4, 3, 5}, torch::kInt64).to(type);
      // The extremes of the type.
      int64_t lo = 0, hi = 0;
      switch (type) {
        case torch::kInt64: lo = std::numeric_limits<int64_t>::min(), hi = std::numeric_limits<int64_t>::max(); break;
        case torch::kInt32: lo = INT32_MIN, hi = INT32_MAX; break;
        case torch::kInt16: lo = INT16_MIN, hi = INT16_MAX; break;
        case torch::kInt8: lo = INT8_MIN, hi = INT8_MAX; break;
        default: lo = 0, hi = 255; break;
      }
      main.view({-1})[0] = lo;
      main.view({-1})[1] = hi;
    }
    out.push_back({"layer." + key + ".weight", main});
    out.push_back({"layer." + key + ".scalar", main.reshape({-1})[2].clone()});  // shape []
    out.push_back({"layer." + key + ".empty", torch::zeros({0}, type)});
    out.push_back({"layer." + key + ".zero_width", torch::zeros({3, 0, 2}, type)});
    // Non-contiguous input: the writer must store it row-major.
    out.push_back({"layer." + key + ".transposed", main.transpose(0, 2)});
  }
  out.push_back({"big", torch::randn({301, 257})});  // several pages
  out.push_back({"größe.ünïcode \"q\"", torch::arange(7, torch::kInt32)});
  out.push_back({"slice_of_storage", torch::arange(40, torch::kFloat64).narrow(0, 13, 9)});
  return out;
}

TEST(SafetensorsInterop, PythonReadsEveryDtypeWeWrite) {
  REQUIRE_PYTHON();
  TempDir dir;
  const auto tensors = every_dtype_we_write();
  const std::map<std::string, std::string> metadata = {
      {"format", "pt"}, {"unicode", "Radlader – ホイールローダ ✓"}, {"quotes \"and\" \\back", "line\nbreak\t"}, {"empty", ""}};
  save_safetensors(dir.file("ours.safetensors"), tensors, metadata);
  json got = run_json("safetensors_ref.py describe " + dir.file("ours.safetensors"));
  ASSERT_TRUE(got.is_object());
  EXPECT_EQ(got["metadata"], json(metadata));
  ASSERT_EQ(got["tensors"].size(), tensors.size());
  for (const auto& t : tensors) {
    ASSERT_TRUE(got["tensors"].contains(t.name)) << t.name;
    expect_same(describe(t.tensor), got["tensors"][t.name], t.name);
  }
}

TEST(SafetensorsInterop, PythonReadsFileWithoutMetadata) {
  REQUIRE_PYTHON();
  TempDir dir;
  save_safetensors(dir.file("plain.safetensors"), {{"w", torch::ones({2, 2}, torch::kBFloat16)}});
  json got = run_json("safetensors_ref.py describe " + dir.file("plain.safetensors"));
  ASSERT_TRUE(got.is_object());
  EXPECT_TRUE(got["metadata"].is_null()) << got["metadata"];
  expect_same(describe(torch::ones({2, 2}, torch::kBFloat16)), got["tensors"]["w"], "w");
}

// ------------------------------------------------------------ Python -> ours

void expect_reads_python_file(const std::string& command, size_t min_tensors) {
  TempDir dir;
  const std::string path = dir.file("python.safetensors");
  json want = run_json("safetensors_ref.py " + command + " " + path);
  ASSERT_TRUE(want.is_object());
  ASSERT_GE(want["tensors"].size(), min_tensors);
  auto file = SafetensorsFile::open(path);
  EXPECT_EQ(json(file->metadata()), want["metadata"]);
  EXPECT_EQ(file->names().size(), want["tensors"].size());
  auto ckpt = Checkpoint::open(path);
  for (const auto& [name, w] : want["tensors"].items()) {
    ASSERT_TRUE(file->contains(name)) << name;
    expect_same(describe(file->tensor(name)), w, command + " " + name);
    expect_same(describe(ckpt.tensor(name)), w, command + " checkpoint " + name);
    EXPECT_EQ(dtype_name(ckpt.info(name).dtype), w["dtype"]) << name;
  }
}

TEST(SafetensorsInterop, ReadsWhatSafetensorsTorchWrites) {
  REQUIRE_PYTHON();
  expect_reads_python_file("write-torch", 33);
}

TEST(SafetensorsInterop, ReadsWhatSafetensorsNumpyWrites) {
  REQUIRE_PYTHON();
  expect_reads_python_file("write-numpy", 27);
}

TEST(SafetensorsInterop, DtypesWeDoNotReadFailOnOneLine) {
  REQUIRE_PYTHON();
  TempDir dir;
  const json written = run_json("safetensors_ref.py write-unsupported " + dir.path());
  ASSERT_TRUE(written.is_object());
  ASSERT_GE(written.size(), 5u);
  for (const auto& [dtype, path] : written.items()) {
    const std::string message = sensvla::testing::error_of([&] { SafetensorsFile::open(path.get<std::string>()); });
    EXPECT_NE(message.find(path.get<std::string>()), std::string::npos) << message;
    EXPECT_NE(message.find("tensor 'x'"), std::string::npos) << message;
    EXPECT_NE(message.find("\"" + dtype + "\""), std::string::npos) << message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  }
}

}  // namespace
}  // namespace sensvla

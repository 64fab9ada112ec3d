// Shared pieces of the Qwen3-VL parity tests against Hugging Face
// transformers (test_vlm_hf_parity*.cpp): checkpoints made by transformers
// (scripts/reference/qwen3vl_make.py), the reference forward
// (scripts/reference/qwen3vl_ref.py), `sensvla vlm forward` run as a user
// runs it, and the tensor-by-tensor comparison.
//
// Errors are measured relative to the reference tensor's scale:
// rel = max|ours - ref| / max|ref|. Every compared tensor prints one
// "[parity] ..." line, so a test log is also the table of figures.
#pragma once

#include <ATen/CPUGeneratorImpl.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/safetensors.h"
#include "io/image_codec.h"
#include "test_util.h"

namespace sensvla::vlm::parity {

using sensvla::testing::run;
using sensvla::testing::run_reference;

inline std::map<std::string, torch::Tensor> read_tensors(const std::string& path) {
  auto file = SafetensorsFile::open(path);
  std::map<std::string, torch::Tensor> out;
  for (const auto& name : file->names()) out[name] = file->tensor(name).clone();
  return out;
}

// A picture that resizes meaningfully: smooth gradients plus seeded noise.
inline std::vector<uint8_t> test_pixels(int h, int w, uint64_t seed) {
  auto gen = at::detail::createCPUGenerator(seed);
  auto noise = torch::randint(-40, 41, {h, w, 3}, gen, torch::kInt64);
  auto y = torch::arange(h).view({h, 1, 1}) * 255 / std::max(h - 1, 1);
  auto x = torch::arange(w).view({1, w, 1}) * 255 / std::max(w - 1, 1);
  auto c = torch::tensor({0, 1, 2}).view({1, 1, 3});
  auto base = (y * (c == 0) + x * (c == 1) + (y + x) / 2 * (c == 2));
  auto img = (base + noise).clamp(0, 255).to(torch::kUInt8).contiguous();
  return {img.data_ptr<uint8_t>(), img.data_ptr<uint8_t>() + img.numel()};
}

inline std::string write_png(const std::string& path, int h, int w, uint64_t seed) {
  auto pixels = test_pixels(h, w, seed);
  io::write_png(path, pixels.data(), w, h);
  return path;
}

inline std::string write_jpeg(const std::string& path, int h, int w, uint64_t seed) {
  auto pixels = test_pixels(h, w, seed);
  auto bytes = io::encode_jpeg(pixels.data(), w, h, 90);
  sensvla::testing::write_bytes(path, std::string(bytes.begin(), bytes.end()));
  return path;
}

// A random checkpoint created and saved by transformers; "" on failure (the
// caller asserts, with the stderr in the message).
inline std::string make_checkpoint(const std::string& dir, const std::string& args, std::string* err) {
  auto r = run_reference("qwen3vl_make.py --out " + dir + " " + args + " --json");
  *err = r.err;
  return r.exit_code == 0 ? dir : "";
}

inline nlohmann::json reference(const std::string& mode, const nlohmann::json& job) {
  auto r = run_reference("qwen3vl_ref.py " + mode, job.dump());
  if (r.exit_code != 0) throw std::runtime_error("qwen3vl_ref.py " + mode + " failed: " + r.err);
  return nlohmann::json::parse(r.out);
}

// `sensvla vlm forward DIR --image ... --prompt '...' --out OUT EXTRA`.
inline sensvla::testing::RunResult ours(const std::string& dir, const std::vector<std::string>& images,
                                        const std::string& prompt, const std::string& out,
                                        const std::string& extra = "") {
  std::string cmd = sensvla::testing::sensvla_binary() + " vlm forward " + dir;
  for (const auto& image : images) cmd += " --image " + image;
  return run(cmd + " --prompt '" + prompt + "' --out " + out + " " + extra);
}

struct Diff {
  double max_abs = 0, scale = 0, rel = 0;
};

inline Diff measure(const torch::Tensor& ours, const torch::Tensor& ref) {
  auto a = ours.to(torch::kFloat64), b = ref.to(torch::kFloat64);
  Diff e;
  e.max_abs = (a - b).abs().max().item<double>();
  e.scale = b.abs().max().item<double>();
  e.rel = e.max_abs / std::max(e.scale, 1e-30);
  return e;
}

// Compares every tensor of the reference file with ours: integer tensors and
// pixel_values exactly, float tensors within `tolerance` relative to scale.
// Returns the largest relative error.
inline double compare_files(const std::string& label, const std::string& ours_path, const std::string& ref_path,
                            double tolerance) {
  auto mine = read_tensors(ours_path), ref = read_tensors(ref_path);
  double worst = 0;
  for (const auto& [name, r] : ref) {
    auto it = mine.find(name);
    if (it == mine.end()) {
      ADD_FAILURE() << label << ": we do not write " << name;
      continue;
    }
    const auto& o = it->second;
    if (o.sizes() != r.sizes()) {
      ADD_FAILURE() << label << ": " << name << " is " << o.sizes() << ", transformers " << r.sizes();
      continue;
    }
    if (!r.is_floating_point() || name == "pixel_values") {
      EXPECT_TRUE(torch::equal(o.to(r.scalar_type()), r)) << label << ": " << name << " differs";
      if (name == "pixel_values")
        std::printf("[parity] %-28s %-16s identical: %s\n", label.c_str(), name.c_str(),
                    torch::equal(o, r) ? "yes" : "NO");
      continue;
    }
    EXPECT_EQ(o.scalar_type(), r.scalar_type()) << label << ": " << name;
    auto e = measure(o, r);
    worst = std::max(worst, e.rel);
    std::printf("[parity] %-28s %-16s max|ref| %.3e  max|diff| %.3e  rel %.2e\n", label.c_str(), name.c_str(), e.scale,
                e.max_abs, e.rel);
    EXPECT_LE(e.rel, tolerance) << label << ": " << name << " max|diff| " << e.max_abs << " against max|ref| "
                                << e.scale;
  }
  for (const auto& [name, o] : mine)
    if (!ref.count(name)) ADD_FAILURE() << label << ": transformers has no " << name << " to compare";
  std::fflush(stdout);
  return worst;
}

// float32: the bound. bfloat16 keeps 8 significant bits (3.9e-3 per
// rounding): with the reference's Conv3d patch embedding (the default of
// `vlm forward`) every tensor has come out bit-identical; the policy's linear
// patch embedding adds the same sums in another order, about 1 output in 4000
// rounds one step apart, LayerNorm spreads that, and over the 2B widths and 3
// layers it reaches 1.8e-2 of the scale. The bound covers both.
constexpr double kFp32Tolerance = 1e-4;
constexpr double kBf16Tolerance = 2e-2;
inline const char* kPrompt = "Lift the bucket to 1.5 m, then dump it slowly \xe2\x86\x92 truck #2.";

struct Case {
  std::string name;
  std::vector<std::string> images;
  std::string dtype = "float32";
  int64_t layers = 0;  // 0 = all
  bool logits = true;
  std::string flags = "";    // more `vlm forward` flags (ours only)
  std::string same_as = "";  // compare with this case's reference instead of running one
};

// Runs the reference once for all cases and ours once per case; compares.
inline void check_cases(const std::string& label, const std::string& dir, const std::vector<Case>& cases,
                        const sensvla::testing::TempDir& tmp) {
  nlohmann::json job = {{"dir", dir}, {"cases", nlohmann::json::array()}};
  std::vector<std::string> names;
  for (const auto& c : cases) {
    if (!c.same_as.empty()) continue;
    names.push_back(c.name);
    job["cases"].push_back({{"images", c.images},
                            {"prompt", kPrompt},
                            {"layers", c.layers > 0 ? nlohmann::json(c.layers) : nlohmann::json()},
                            {"dtype", c.dtype},
                            {"logits", c.logits},
                            {"out", tmp.file("ref-" + c.name + ".safetensors")}});
  }
  auto ref = reference("forward", job);
  EXPECT_EQ(ref["cases"].size(), names.size());
  for (const auto& c : cases) {
    const std::string ref_name = c.same_as.empty() ? c.name : c.same_as;
    std::string extra = std::string("--dtype ") + (c.dtype == "float32" ? "f32" : "bf16");
    if (c.layers > 0) extra += " --layers " + std::to_string(c.layers);
    if (c.logits) extra += " --logits";
    extra += " " + c.flags;
    auto out = tmp.file("ours-" + c.name + ".safetensors");
    auto r = ours(dir, c.images, kPrompt, out, extra);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    compare_files(label + " " + c.name, out, tmp.file("ref-" + ref_name + ".safetensors"),
                  c.dtype == "float32" ? kFp32Tolerance : kBf16Tolerance);
  }
}

}  // namespace sensvla::vlm::parity

#define SKIP_WITHOUT_REFERENCE()                         \
  if (sensvla::testing::reference_python().empty()) \
  GTEST_SKIP() << "no pinned Python environment (scripts/setup.sh)"

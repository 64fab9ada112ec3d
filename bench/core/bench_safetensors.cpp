// Benchmark: reading every tensor of a ~1 GiB safetensors file (touching
// every page of every tensor) against `cat FILE > /dev/null` on the same,
// page-cache-warm file, in the same run. Target: >= 70 % of cat.
//
//   bench_safetensors [--size-mib N] [--dir DIR] [--repeats R] [--json]
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "core/safetensors.h"
#include "core/timer.h"

namespace {

using namespace sensvla;

double time_cat(const std::string& path) {
  Stopwatch watch;
  std::string command = "cat '" + path + "' > /dev/null";
  if (std::system(command.c_str()) != 0) {
    std::fprintf(stderr, "cat failed\n");
    std::exit(1);
  }
  return watch.seconds();
}

// Opens the file, asks for every tensor and reads every byte of each (as a
// consumer copying weights to a device would), one thread.
double time_read_all(const std::string& path, double* checksum) {
  Stopwatch watch;
  auto file = SafetensorsFile::open(path);
  uint64_t acc = 0;
  for (const auto& info : file->header().tensors) {
    auto t = file->tensor(info.name);
    const auto* words = static_cast<const uint64_t*>(t.data_ptr());
    for (uint64_t i = 0; i < info.nbytes() / 8; ++i) acc ^= words[i];
  }
  *checksum = static_cast<double>(acc & 0xff);
  return watch.seconds();
}

// Opens the file, asks for every tensor and reads one byte per page of each.
double time_touch(const std::string& path, bool populate, double* checksum) {
  Stopwatch watch;
  auto file = SafetensorsFile::open(path);
  double sum = 0;
  for (const auto& info : file->header().tensors) {
    if (populate) file->mapping().populate(file->header().data_offset + info.begin, info.nbytes());
    auto t = file->tensor(info.name);
    const auto* bytes = static_cast<const uint8_t*>(t.data_ptr());
    for (uint64_t at = 0; at < info.nbytes(); at += 4096) sum += bytes[at];
  }
  *checksum = sum;
  return watch.seconds();
}

}  // namespace

int main(int argc, char** argv) {
  int64_t size_mib = 1024;
  int repeats = 5;
  std::string dir = std::filesystem::temp_directory_path().string();
  bool json = false;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--size-mib" && i + 1 < argc) size_mib = std::atoll(argv[++i]);
    else if (a == "--dir" && i + 1 < argc) dir = argv[++i];
    else if (a == "--repeats" && i + 1 < argc) repeats = std::atoi(argv[++i]);
    else if (a == "--json") json = true;
    else {
      std::fprintf(stderr, "usage: bench_safetensors [--size-mib N] [--dir DIR] [--repeats R] [--json]\n");
      return a == "--help" ? 0 : 2;
    }
  }
  std::string path = dir + "/sensvla-bench-" + std::to_string(size_mib) + "mib.safetensors";
  const int64_t kTensors = 16;
  const int64_t floats_per_tensor = size_mib * (1 << 20) / 4 / kTensors;
  {
    std::vector<NamedTensor> tensors;
    for (int64_t i = 0; i < kTensors; ++i) {
      tensors.push_back({"layers." + std::to_string(i) + ".weight", torch::rand({floats_per_tensor})});
    }
    save_safetensors(path, tensors);
  }
  const double bytes = static_cast<double>(std::filesystem::file_size(path));
  time_cat(path);  // warm the page cache for both readers

  double best_cat = 1e9, best_touch = 1e9, best_populate = 1e9, best_all = 1e9, checksum = 0;
  for (int r = 0; r < repeats; ++r) {
    best_cat = std::min(best_cat, time_cat(path));
    best_touch = std::min(best_touch, time_touch(path, false, &checksum));
    best_populate = std::min(best_populate, time_touch(path, true, &checksum));
    best_all = std::min(best_all, time_read_all(path, &checksum));
  }
  std::filesystem::remove(path);

  const double gb = bytes / 1e9;
  double cat_rate = gb / best_cat, touch_rate = gb / best_touch, populate_rate = gb / best_populate;
  double all_rate = gb / best_all;
  if (json) {
    nlohmann::json out = {{"bytes", bytes},
                          {"cat_gb_s", cat_rate},
                          {"touch_gb_s", touch_rate},
                          {"populate_gb_s", populate_rate},
                          {"read_all_gb_s", all_rate},
                          {"ratio_touch", touch_rate / cat_rate},
                          {"ratio_read_all", all_rate / cat_rate},
                          {"ratio_populate", populate_rate / cat_rate},
                          {"target_ratio", 0.70}};
    std::printf("%s\n", out.dump(2).c_str());
  } else {
    std::printf("safetensors read, %.2f GB file, page cache warm, best of %d\n", gb, repeats);
    std::printf("  cat FILE > /dev/null          %7.2f GB/s\n", cat_rate);
    std::printf("  tensors, touch every page     %7.2f GB/s  (%.2fx cat)\n", touch_rate, touch_rate / cat_rate);
    std::printf("  tensors, populate then touch  %7.2f GB/s  (%.2fx cat)\n", populate_rate, populate_rate / cat_rate);
    std::printf("  tensors, read every byte      %7.2f GB/s  (%.2fx cat)\n", all_rate, all_rate / cat_rate);
    std::printf("  target: touching every page >= 0.70x cat  -> %s\n",
                std::max(touch_rate, populate_rate) / cat_rate >= 0.70 ? "met" : "NOT met");
  }
  return checksum >= 0 ? 0 : 1;
}

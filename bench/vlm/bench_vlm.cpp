// Backbone benchmarks (issue 6). Input for every latency figure: two
// 384×384 RGB views (144 visual tokens each), a 24-token text prompt inside
// the chat template, and the state token.
//
//   bench_vlm tiny [--repeats N]
//       tiny random checkpoint (float32) on CPU: preprocessing and forward ms.
//   bench_vlm 2b [--layers 14] [--repeats N] [--dir DIR] [--keep]
//       Qwen3-VL-2B shapes with random bf16 weights, written to $TMPDIR by a
//       child process (so writing does not count towards this process's
//       RSS) unless --dir names an existing one, deleted afterwards unless
//       --keep. Reports the kept tensors' bytes against peak RSS after the
//       truncated load with every kept page touched, then forward ms in bf16.
//
// The comparison with transformers (scripts/reference/bench_vlm_hf.py drives
// it, each side in its own process so that peak RSS is its own):
//   bench_vlm write-tiny DIR | write-2b DIR     random checkpoints (f32 / bf16)
//   bench_vlm inputs DIR OUT.safetensors
//       the standard input, preprocessed by us for DIR's image config:
//       input_ids [T], pixel_values [N, 1536], image_grid_thw [2, 3]
//   bench_vlm forward DIR --inputs FILE [--dtype f32|bf16] [--layers N]
//                     [--repeats N] [--threads N] [--profile TRACE] [--json]
//       load + forward (vision tower + decoder, no state token) on exactly
//       those tensors: median ms after one warm-up, load s, peak RSS; the
//       vision tower alone, timed the same way; with --profile, one more
//       forward under the LibTorch profiler, written as a Chrome trace.
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <torch/csrc/autograd/profiler_legacy.h>

#include "core/safetensors.h"
#include "core/timer.h"
#include "vlm/image_preprocess.h"
#include "vlm/model.h"
#include "vlm/position_ids.h"
#include "vlm/random_checkpoint.h"

namespace {

using namespace sensvla;
using namespace sensvla::vlm;

// Peak resident set (VmHWM) in bytes.
uint64_t peak_rss() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::stoull(line.substr(6)) * 1024;
  return 0;
}

// User + system CPU time of the whole process (every thread), ms.
double process_cpu_ms() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  auto ms = [](const timeval& t) { return t.tv_sec * 1e3 + t.tv_usec / 1e3; };
  return ms(u.ru_utime) + ms(u.ru_stime);
}

// Busy CPU time of the whole machine (every process), ms, from /proc/stat:
// beside process_cpu_ms() it tells how much of a run other processes took.
double machine_busy_ms() {
  std::ifstream in("/proc/stat");
  std::string cpu;
  double user = 0, nice = 0, system = 0, idle = 0, iowait = 0, irq = 0, softirq = 0, steal = 0;
  in >> cpu >> user >> nice >> system >> idle >> iowait >> irq >> softirq >> steal;
  return (user + nice + system + irq + softirq + steal) * 1e3 / static_cast<double>(sysconf(_SC_CLK_TCK));
}

BackboneInput bench_input(const Qwen3VLConfig& c, int64_t max_pixels, double* preprocess_ms) {
  auto gen = at::detail::createCPUGenerator(1);
  std::vector<torch::Tensor> views = {torch::randint(0, 256, {384, 384, 3}, gen, torch::kInt64).to(torch::kUInt8),
                                      torch::randint(0, 256, {384, 384, 3}, gen, torch::kInt64).to(torch::kUInt8)};
  Stopwatch w;
  auto pre = preprocess_views(views, c.image, max_pixels);
  *preprocess_ms = w.millis();
  std::vector<int64_t> text;
  for (int64_t i = 0; i < 24; ++i) text.push_back(1000 + i * 37);
  BackboneInput in;
  in.ids = {build_prompt_ids(text, pre.grids, c.vision.spatial_merge_size)};
  in.pixel_values = pre.pixel_values;
  in.grids = pre.grids;
  in.state = torch::randn({1, kStateDim}, gen, torch::kFloat32);
  return in;
}

// Median forward time over `repeats` runs after one warm-up.
double time_forward(Qwen3VL& m, const BackboneInput& in, int repeats, int64_t* tokens) {
  torch::NoGradGuard no_grad;
  *tokens = m->forward(in).hidden.size(1);
  std::vector<double> ms;
  for (int i = 0; i < repeats; ++i) {
    Stopwatch w;
    auto out = m->forward(in);
    ms.push_back(w.millis());
  }
  std::sort(ms.begin(), ms.end());
  return ms[ms.size() / 2];
}

std::string flag(int argc, char** argv, const std::string& name, const std::string& fallback) {
  for (int i = 2; i + 1 < argc; ++i)
    if (argv[i] == name) return argv[i + 1];
  return fallback;
}
bool has(int argc, char** argv, const std::string& name) {
  for (int i = 2; i < argc; ++i)
    if (argv[i] == name) return true;
  return false;
}

int bench_tiny(int repeats) {
  auto dir = (std::filesystem::temp_directory_path() / "sensvla-bench-vlm-tiny").string();
  write_random_checkpoint(dir, tiny_qwen3vl_config(), {});
  Qwen3VLOptions o;
  o.n_layers = 3;  // configs/tiny.toml
  o.state_mlp_hidden = 64;
  auto m = load_qwen3vl(dir, o).model;
  double pre_ms = 0;
  auto in = bench_input(m->config, 0, &pre_ms);
  int64_t tokens = 0;
  double ms = time_forward(m, in, repeats, &tokens);
  std::printf(
      "tiny (3 of 4 blocks, f32, CPU, %d threads): %lld tokens, preprocess %.1f ms, forward %.1f ms (median of %d)\n",
      at::get_num_threads(), static_cast<long long>(tokens), pre_ms, ms, repeats);
  std::filesystem::remove_all(dir);
  return 0;
}

int bench_2b(int argc, char** argv) {
  int64_t layers = std::stoll(flag(argc, argv, "--layers", "14"));
  int repeats = std::stoi(flag(argc, argv, "--repeats", "2"));
  std::string dir = flag(argc, argv, "--dir", "");
  bool made = dir.empty();
  if (made) {
    dir = (std::filesystem::temp_directory_path() / "sensvla-bench-vlm-2b").string();
    Stopwatch w;
    std::string cmd = std::string(argv[0]) + " write-2b " + dir;
    if (std::system(cmd.c_str()) != 0) {
      std::fprintf(stderr, "writing the 2B checkpoint failed\n");
      return 1;
    }
    std::printf("wrote random 2B checkpoint (bf16) in %.1f s\n", w.seconds());
  }
  uint64_t base = peak_rss();
  Qwen3VLOptions o;
  o.n_layers = layers;
  o.dtype = torch::kBFloat16;
  Stopwatch load;
  auto loaded = load_qwen3vl(dir, o);
  double load_s = load.seconds();
  {
    // Touch every kept byte, as a forward would: the figure then counts the
    // whole model resident, not just the pages read so far.
    torch::NoGradGuard no_grad;
    double sink = 0;
    for (const auto& p : loaded.model->parameters()) sink += p.to(torch::kFloat32).sum().item<double>() * 0;
    (void)sink;
  }
  uint64_t kept = loaded.report.bytes, peak = peak_rss();
  std::printf(
      "2B shape, %lld of 28 blocks, bf16: kept tensors %.3f GB; peak RSS %.3f GB = %.3f x kept "
      "(%.3f GB before loading); load %.2f s, %lld tensors of dropped blocks not read\n",
      static_cast<long long>(layers), kept / 1e9, peak / 1e9, static_cast<double>(peak) / kept, base / 1e9, load_s,
      static_cast<long long>(loaded.report.dropped));
  double pre_ms = 0;
  auto in = bench_input(loaded.model->config, 448 * 448, &pre_ms);
  int64_t tokens = 0;
  double ms = time_forward(loaded.model, in, repeats, &tokens);
  std::printf(
      "2B shape forward (%lld blocks, bf16, CPU, %d threads): %lld tokens, preprocess %.1f ms, forward %.0f ms "
      "(median of %d)\n",
      static_cast<long long>(layers), at::get_num_threads(), static_cast<long long>(tokens), pre_ms, ms, repeats);
  if (made && !has(argc, argv, "--keep")) std::filesystem::remove_all(dir);
  return 0;
}

// The standard input (two 384x384 views, 24 text tokens), no state token.
int write_inputs(const std::string& dir, const std::string& out) {
  auto config = load_qwen3vl_config(dir);
  double pre_ms = 0;
  auto in = bench_input(config, 448 * 448, &pre_ms);
  std::vector<int64_t> thw;
  for (const auto& g : in.grids) thw.insert(thw.end(), g.begin(), g.end());
  save_safetensors(out, {{"input_ids", torch::tensor(in.ids[0], torch::kInt64)},
                         {"pixel_values", in.pixel_values},
                         {"image_grid_thw", torch::tensor(thw, torch::kInt64).view({-1, 3})}});
  return 0;
}

BackboneInput read_inputs(const std::string& path) {
  auto f = SafetensorsFile::open(path);
  BackboneInput in;
  auto ids = f->tensor("input_ids").contiguous();
  in.ids = {std::vector<int64_t>(ids.data_ptr<int64_t>(), ids.data_ptr<int64_t>() + ids.numel())};
  in.pixel_values = f->tensor("pixel_values").clone();
  auto thw = f->tensor("image_grid_thw");
  for (int64_t i = 0; i < thw.size(0); ++i)
    in.grids.push_back({thw[i][0].item<int64_t>(), thw[i][1].item<int64_t>(), thw[i][2].item<int64_t>()});
  return in;
}

int bench_forward(int argc, char** argv) {
  if (argc < 3) return 2;
  const std::string dir = argv[2];
  const std::string dtype = flag(argc, argv, "--dtype", "f32");
  const int repeats = std::stoi(flag(argc, argv, "--repeats", "3"));
  const int threads = std::stoi(flag(argc, argv, "--threads", "0"));
  if (threads > 0) {
    at::set_num_threads(threads);
    at::set_num_interop_threads(1);
  }
  Qwen3VLOptions o;
  o.n_layers = std::stoll(flag(argc, argv, "--layers", "0"));
  o.dtype = dtype == "bf16" ? torch::kBFloat16 : torch::kFloat32;
  o.state_mlp_hidden = 0;
  Stopwatch load;
  auto m = load_qwen3vl(dir, o).model;
  m->eval();
  const double load_s = load.seconds();
  auto in = read_inputs(flag(argc, argv, "--inputs", ""));
  int64_t tokens = 0;
  std::vector<double> ms, cpu_ms, foreign, vision_ms;
  const double cores = static_cast<double>(sysconf(_SC_NPROCESSORS_ONLN));
  {
    torch::NoGradGuard no_grad;
    tokens = m->forward(in).hidden.size(1);  // warm-up
    for (int i = 0; i < repeats; ++i) {
      double cpu = process_cpu_ms(), busy = machine_busy_ms();
      Stopwatch w;
      auto out = m->forward(in);
      ms.push_back(w.millis());
      cpu_ms.push_back(process_cpu_ms() - cpu);
      // Share of the machine other processes used meanwhile (0 = we ran alone).
      foreign.push_back(std::max(0.0, machine_busy_ms() - busy - cpu_ms.back()) / (ms.back() * cores));
    }
    for (int i = 0; i < repeats; ++i) {
      Stopwatch w;
      auto out = m->visual(in.pixel_values, in.grids);
      vision_ms.push_back(w.millis());
    }
    const std::string trace = flag(argc, argv, "--profile", "");
    if (!trace.empty()) {
      torch::autograd::profiler::RecordProfile guard(trace);
      m->forward(in);
    }
  }
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  nlohmann::json r = {{"side", "ours"},
                      {"dtype", dtype},
                      {"layers", m->n_layers()},
                      {"tokens", tokens},
                      {"threads", at::get_num_threads()},
                      {"ms", ms},
                      {"median_ms", median(ms)},
                      {"cpu_ms", cpu_ms},
                      {"foreign", foreign},
                      {"vision_ms", vision_ms},
                      {"vision_median_ms", median(vision_ms)},
                      {"load_s", load_s},
                      {"peak_rss_bytes", peak_rss()}};
  if (has(argc, argv, "--json"))
    std::printf("%s\n", r.dump().c_str());
  else
    std::printf(
        "ours %s, %lld blocks, %lld tokens, %d threads: forward %.1f ms (vision tower %.1f ms; medians of %d), "
        "load %.2f s, peak RSS %.3f GB\n",
        dtype.c_str(), static_cast<long long>(m->n_layers()), static_cast<long long>(tokens), at::get_num_threads(),
        median(ms), median(vision_ms), repeats, load_s, peak_rss() / 1e9);
  return 0;
}

int run(int argc, char** argv) {
  std::string mode = argc > 1 ? argv[1] : "";
  if (mode == "forward") return bench_forward(argc, argv);
  if (mode == "inputs" && argc > 3) return write_inputs(argv[2], argv[3]);
  if (mode == "write-tiny" && argc > 2) {
    write_random_checkpoint(argv[2], tiny_qwen3vl_config(), {});
    return 0;
  }
  if (mode == "tiny") return bench_tiny(std::stoi(flag(argc, argv, "--repeats", "5")));
  if (mode == "2b") return bench_2b(argc, argv);
  if (mode == "write-2b" && argc > 2) {
    RandomCheckpointOptions o;
    o.dtype = torch::kBFloat16;
    o.shards = 4;
    write_random_checkpoint(argv[2], qwen3vl_2b_config(), o);
    return 0;
  }
  std::fprintf(stderr,
               "usage: bench_vlm tiny [--repeats N] | 2b [--layers N] [--repeats N] [--dir DIR] [--keep]\n"
               "       bench_vlm write-tiny DIR | write-2b DIR | inputs DIR OUT.safetensors\n"
               "       bench_vlm forward DIR --inputs FILE [--dtype f32|bf16] [--layers N] [--repeats N] "
               "[--threads N] [--json]\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_vlm: %s\n", e.what());
    return 2;
  }
}

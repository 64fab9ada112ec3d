// Policy latency benchmark: write a random checkpoint, load it through
// Policy::load, time act() and its stages, plus the uncached-solve reference.
#include "harness/policy_bench.h"

#include <ATen/CPUGeneratorImpl.h>
#include <c10/core/InferenceMode.h>
#include <stdlib.h>
#include <torch/cuda.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "core/build_paths.h"
#include "core/device.h"
#include "core/error.h"
#include "core/progress.h"
#include "harness/stats.h"
#include "lidar/encoder.h"
#include "lidar/encoder_io.h"
#include "policy/policy_impl.h"
#include "vlm/image_preprocess.h"
#include "vlm/random_checkpoint.h"

namespace sensvla::policy {

namespace fs = std::filesystem;

namespace {

// Scratch directory removed on every exit path.
struct ScratchDir {
  ScratchDir() {
    std::string pattern = (fs::temp_directory_path() / "sensvla-bench-policy-XXXXXX").string();
    if (!mkdtemp(pattern.data())) throw_bad_input("bench policy: cannot create a directory in " + pattern);
    path = pattern;
  }
  ~ScratchDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::string path;
};

int64_t rss_kb() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmRSS:", 0) == 0) return std::stoll(line.substr(6));
  return 0;
}

std::string config_path(const std::string& name) {
  if (fs::exists(name)) return name;
  const std::string path = build_paths::source_path("configs/" + name + ".toml");
  if (!fs::exists(path)) throw_bad_input("--config: '" + name + "': neither a file nor configs/" + name + ".toml");
  return path;
}

// A random Qwen3-VL with the config's kept layers (only those are written).
std::string write_random_vlm(const Config& config, const std::string& dir, const std::string& tokenizer) {
  const bool two_b = config.name == "sensvla-2b";
  auto vc = two_b ? vlm::qwen3vl_2b_config() : vlm::tiny_qwen3vl_config(std::max(config.vlm.n_layers, 3));
  vc.text.num_hidden_layers = config.vlm.n_layers;
  vc.validate("bench policy");
  vlm::RandomCheckpointOptions o;
  o.dtype = two_b ? torch::kBFloat16 : torch::kFloat32;
  o.tokenizer_json = tokenizer;
  vlm::write_random_checkpoint(dir, vc, o);
  return dir;
}

Observation bench_observation(const Config& config, const PolicyBenchOptions& options) {
  auto gen = at::detail::createCPUGenerator(1);
  auto image = [&] {
    auto t = torch::randint(0, 256, {options.image_size, options.image_size, 3}, gen, torch::kInt64).to(torch::kUInt8);
    return RgbImage{options.image_size, options.image_size,
                    std::vector<uint8_t>(t.data_ptr<uint8_t>(), t.data_ptr<uint8_t>() + t.numel())};
  };
  Observation obs;
  obs.front = image();
  obs.rear = image();
  obs.history.assign(static_cast<size_t>(config.data.history_length), obs.state);
  // Points spread over the config's grid, with a time lag inside the 0.5 s window.
  auto u = torch::rand({options.points, 5}, gen);
  auto lo = torch::tensor({config.lidar.x_min, config.lidar.y_min, config.lidar.z_min, 0.0, 0.0}, torch::kFloat64);
  auto hi = torch::tensor({config.lidar.x_max, config.lidar.y_max, config.lidar.z_max, 1.0, 0.5}, torch::kFloat64);
  auto pts = (lo + u.to(torch::kFloat64) * (hi - lo)).to(torch::kFloat32).contiguous();
  obs.points.assign(pts.data_ptr<float>(), pts.data_ptr<float>() + pts.numel());
  obs.prompt = "drive to the gravel pile, fill the bucket and carry the load back to the truck on the left";
  return obs;
}

// The guidance a runtime would send one step after `plan` was computed:
// the plan's steps 1 .. frozen as the frozen prefix.
Guidance bench_guidance(const ActionChunk& plan, int frozen) {
  if (frozen >= plan.steps)
    throw_bad_input("bench policy: --guided must be below the chunk length " + std::to_string(plan.steps));
  Guidance g;
  g.prefix_steps = frozen;
  g.prefix.assign(plan.values.begin() + kActionDim, plan.values.begin() + (1 + frozen) * kActionDim);
  return g;
}

void sync(const torch::Device& d) {
  if (d.is_cuda()) torch::cuda::synchronize();
}

}  // namespace

namespace {

// Vision tower alone and the uncached solve, on the inputs act() builds.
struct PartTimes {
  double vit_ms = 0, uncached_ms = 0;
};

PartTimes time_parts(Policy::Impl& p, const Observation& obs) {
  c10::InferenceMode inference;
  StageTimes ignore;
  auto in = p.inputs(obs, ignore);
  PartTimes t;
  Stopwatch w;
  if (!in.vlm.grids.empty()) p.model->vlm->visual(in.vlm.pixel_values, in.vlm.grids);
  sync(p.device);
  t.vit_ms = w.millis();
  auto context = p.model->encode(in);
  sync(p.device);
  w.reset();
  auto& e = p.model->expert;
  auto field = [&](const torch::Tensor& x, const torch::Tensor& tt) { return e->forward_uncached(x, tt, context); };
  integrate(field, p.noise, parse_solver(p.state.config.flow.solver), p.state.config.flow.steps);
  sync(p.device);
  t.uncached_ms = w.millis();
  return t;
}

Policy make_policy(const PolicyBenchOptions& options, const ScratchDir& scratch, Config* config) {
  *config = load_config(config_path(options.config));
  const std::string tokenizer = !options.tokenizer.empty() ? options.tokenizer : build_paths::qwen3_tokenizer_json();
  if (!fs::exists(tokenizer)) throw_bad_input("--tokenizer: " + tokenizer + ": missing");
  if (config->vlm.checkpoint.empty())
    config->vlm.checkpoint = write_random_vlm(*config, scratch.path + "/vlm", tokenizer);
  auto kind = parse_model_kind(options.model);
  torch::Device device = parse_device(options.device);
  SaveOptions save;
  {
    std::string bev_dir;
    if (kind == ModelKind::SensVLA) {  // a random frozen encoder for the config's grid
      bev_dir = scratch.path + "/bev";
      lidar::PointPillarsEncoder encoder(config->lidar);
      lidar::save_encoder(*encoder, *config, bev_dir);
    }
    auto model = build_policy_model(*config, kind, device, "", bev_dir);
    NormStats stats;  // identity statistics: the benchmark measures time, not units
    for (auto* c : {&stats.state, &stats.action}) {
      const int n = c == &stats.state ? kStateDim : kActionDim;
      for (int i = 0; i < n; ++i) {
        c->names.push_back(c == &stats.state ? kStateNames[static_cast<size_t>(i)]
                                             : kActionNames[static_cast<size_t>(i)]);
        c->mean.push_back(0), c->std.push_back(1), c->min.push_back(-1), c->max.push_back(1);
        c->q01.push_back(-1), c->q99.push_back(1);
      }
      c->count = 1;
    }
    save_policy_checkpoint(model, stats, scratch.path + "/policy", save);
  }
  return Policy::load(scratch.path + "/policy", options.device);
}

}  // namespace

PolicyBenchResult run_policy_bench(const PolicyBenchOptions& options) {
  if (options.repeats < 1 || options.warmup < 0) throw_bad_input("bench policy: --repeats must be >= 1 and --warmup >= 0");
  if (options.image_size < 32) throw_bad_input("bench policy: --image-size must be >= 32");
  if (options.guided < 0) throw_bad_input("bench policy: --guided must be >= 0");
  ScratchDir scratch;
  Stopwatch setup;
  Config config;
  Policy policy = make_policy(options, scratch, &config);
  PolicyBenchResult r;
  r.setup_s = setup.seconds();
  r.config = config.name;
  r.device = options.device;
  r.model = options.model;
  r.solver = config.flow.solver;
  r.steps = config.flow.steps;
  r.evaluations = evaluations(parse_solver(config.flow.solver), config.flow.steps);
  auto obs = bench_observation(config, options);
  auto& impl = policy.impl();

  Progress progress("bench policy", options.warmup + options.repeats, ProgressOptions{"act", options.quiet});
  Guidance guidance;
  if (options.guided > 0) guidance = bench_guidance(policy.act(obs), options.guided);
  for (int i = 0; i < options.warmup; ++i, progress.advance()) {
    policy.act(obs);
    if (options.guided > 0) policy.act(obs, Ablation{}, guidance);
  }
  const int64_t rss_after_warmup = rss_kb();
  std::vector<double> act_ms, vit_ms, uncached_ms, guided_act_ms, guided_expert_ms;
  std::vector<std::pair<std::string, std::vector<double>>> stages;
  for (int i = 0; i < options.repeats; ++i, progress.advance()) {
    Stopwatch w;
    policy.act(obs);
    act_ms.push_back(w.millis());
    for (const auto& [name, ms] : policy.last_stage_ms()) {
      auto it = std::find_if(stages.begin(), stages.end(), [&](const auto& s) { return s.first == name; });
      if (it == stages.end()) it = stages.insert(stages.end(), {name, {}});
      it->second.push_back(ms);
    }
    if (options.guided > 0) {
      Stopwatch g;
      policy.act(obs, Ablation{}, guidance);
      guided_act_ms.push_back(g.millis());
      for (const auto& [name, ms] : policy.last_stage_ms())
        if (name == "expert") guided_expert_ms.push_back(ms);
    }
    auto parts = time_parts(impl, obs);
    vit_ms.push_back(parts.vit_ms);
    uncached_ms.push_back(parts.uncached_ms);
  }
  progress.finish();
  r.rss_growth_kb = rss_kb() - rss_after_warmup;
  for (auto& [name, v] : stages) {
    if (name == "vlm") {
      // The tower runs inside the VLM forward; its own run gives vit, the
      // rest is the decoder (clamped: the two are separate noisy runs).
      r.stages_ms.emplace_back("vlm", bench::median(v));
      r.stages_ms.emplace_back("vit", bench::median(vit_ms));
      r.stages_ms.emplace_back("decoder", std::max(0.0, bench::median(v) - bench::median(vit_ms)));
    } else {
      r.stages_ms.emplace_back(name, bench::median(v));
    }
  }
  r.act_ms_median = bench::median(act_ms);
  r.act_ms_p90 = bench::percentile(act_ms, 0.9);
  r.act_ms_min = *std::min_element(act_ms.begin(), act_ms.end());
  r.solve_uncached_ms_median = bench::median(uncached_ms);
  if (options.guided > 0) {
    r.guided_prefix_steps = guidance.prefix_steps;
    r.guided_act_ms_median = bench::median(guided_act_ms);
    r.guided_expert_ms_median = bench::median(guided_expert_ms);
  }
  {
    c10::InferenceMode inference;
    StageTimes ignore;
    auto in = impl.inputs(obs, ignore);
    r.context_tokens = impl.model->encode(in).context.size(1);
    r.visual_tokens = in.vlm.pixel_values.defined() ? in.vlm.pixel_values.size(0) / 4 : 0;  // 2x2 merge
  }
  return r;
}

std::string policy_bench_json(const PolicyBenchResult& result) {
  nlohmann::json stages = nlohmann::json::object();
  double expert = 0;
  for (const auto& [name, ms] : result.stages_ms) {
    stages[name] = ms;
    if (name == "expert") expert = ms;
  }
  nlohmann::json j = {{"config", result.config},
                      {"device", result.device},
                      {"model", result.model},
                      {"solver", result.solver},
                      {"steps", result.steps},
                      {"expert_evaluations", result.evaluations},
                      {"visual_tokens", result.visual_tokens},
                      {"context_tokens", result.context_tokens},
                      {"stages_ms", stages},
                      {"act_ms_median", result.act_ms_median},
                      {"act_ms_p90", result.act_ms_p90},
                      {"act_ms_min", result.act_ms_min},
                      {"reference",
                       {{"what", "expert solve recomputing cross-attention keys/values per evaluation"},
                        {"solve_uncached_ms_median", result.solve_uncached_ms_median},
                        {"speedup", expert > 0 ? result.solve_uncached_ms_median / expert : 0.0}}},
                      {"rss_growth_kb", result.rss_growth_kb},
                      {"setup_s", result.setup_s}};
  if (result.guided_prefix_steps > 0) {
    j["guided"] = {{"what", "act() with real-time chunking's guided solve (one VJP per expert evaluation)"},
                   {"prefix_steps", result.guided_prefix_steps},
                   {"act_ms_median", result.guided_act_ms_median},
                   {"expert_ms_median", result.guided_expert_ms_median},
                   {"expert_ratio", expert > 0 ? result.guided_expert_ms_median / expert : 0.0}};
  }
  return j.dump(2);
}

std::string policy_bench_text(const PolicyBenchResult& result) {
  std::string s = "policy " + result.model + " (" + result.config + ", " + result.device + ", " + result.solver + " x" +
                  std::to_string(result.steps) + " = " + std::to_string(result.evaluations) + " expert evaluations, " +
                  std::to_string(result.visual_tokens) + " visual tokens)\n";
  char line[160];
  double expert = 0;
  for (const auto& [name, ms] : result.stages_ms) {
    std::snprintf(line, sizeof line, "  %-12s %9.3f ms\n", name.c_str(), ms);
    s += line;
    if (name == "expert") expert = ms;
  }
  std::snprintf(line, sizeof line, "  act          %9.3f ms median (p90 %.3f, min %.3f)\n", result.act_ms_median,
                result.act_ms_p90, result.act_ms_min);
  s += line;
  std::snprintf(line, sizeof line, "  reference: uncached solve %.3f ms, cached is %.2fx faster\n",
                result.solve_uncached_ms_median, expert > 0 ? result.solve_uncached_ms_median / expert : 0.0);
  s += line;
  if (result.guided_prefix_steps > 0) {
    std::snprintf(line, sizeof line, "  guided (%d frozen steps): act %.3f ms, expert %.3f ms = %.2fx the unguided\n",
                  result.guided_prefix_steps, result.guided_act_ms_median, result.guided_expert_ms_median,
                  expert > 0 ? result.guided_expert_ms_median / expert : 0.0);
    s += line;
  }
  std::snprintf(line, sizeof line, "  RSS growth over the timed calls: %lld kB\n",
                static_cast<long long>(result.rss_growth_kb));
  return s + line;
}

}  // namespace sensvla::policy

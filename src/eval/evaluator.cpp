// The evaluation run (see evaluator.h): checkpoint + dataset -> prediction
// records per ablation -> metrics and report files.
#include "eval/evaluator.h"

#include <ATen/CPUGeneratorImpl.h>
#include <torch/torch.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <sstream>

#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/progress.h"
#include "core/splitmix.h"
#include "core/timer.h"
#include "data/dataset.h"
#include "data/loader.h"
#include "data/transforms.h"
#include "eval/diagnostics.h"
#include "eval/phase.h"
#include "eval/report.h"
#include "policy/batch_input.h"
#include "policy/checkpoint.h"
#include "policy/model.h"
#include "policy/observation.h"
#include "text/tokenizer.h"

namespace sensvla::eval {
namespace fs = std::filesystem;

const std::vector<std::string>& all_ablations() {
  static const std::vector<std::string> names = {"full", "img-blur", "no-state-hist", "no-bev", "no-cam"};
  return names;
}

namespace {

// [A, 6] standard normal noise of draw k of the sample at position i.
torch::Tensor sample_noise(uint64_t seed, int64_t position, int draw, int64_t steps) {
  const uint64_t s = splitmix64(splitmix64(splitmix64(seed) ^ uint64_t(position)) ^ uint64_t(draw));
  auto gen = at::detail::createCPUGenerator(s);
  return at::normal(0.0, 1.0, {steps, kActionDim}, gen, torch::TensorOptions().dtype(torch::kFloat32));
}

std::string abs_path(const std::string& p) { return fs::absolute(p).lexically_normal().string(); }

Chunk to_chunk(const float* values) {
  Chunk c{};
  for (int k = 0; k < kChunk; ++k)
    for (int d = 0; d < kActionDim; ++d) c[k][d] = values[k * kActionDim + d];
  return c;
}

int64_t json_int(const nlohmann::json& j, const char* key) {
  return j.contains(key) && j[key].is_number_integer() ? j[key].get<int64_t>() : 0;
}

// Blurs every view of a collated batch in place (the img-blur transform, on [B, V, H, W, 3] uint8).
void blur_batch(data::Batch& batch, double sigma) {
  if (!batch.images.defined() || batch.images.dim() != 5 || batch.images.size(2) == 0) return;
  batch.images = batch.images.contiguous().clone();
  const int64_t b = batch.images.size(0), v = batch.images.size(1);
  const int64_t h = batch.images.size(2), w = batch.images.size(3), bytes = h * w * 3;
  uint8_t* base = batch.images.data_ptr<uint8_t>();
  io::RgbImage image;
  image.width = static_cast<int>(w);
  image.height = static_cast<int>(h);
  for (int64_t i = 0; i < b * v; ++i) {
    image.pixels.assign(base + i * bytes, base + (i + 1) * bytes);
    data::gaussian_blur(image, sigma);
    std::copy(image.pixels.begin(), image.pixels.end(), base + i * bytes);
  }
}

// Evaluation of every ablation. The fast path reads each batch once and
// derives the ablations from it: the BEV tokens are computed once (no
// ablation changes the cloud), no-bev and no-state-hist only mask tokens of
// the full context, and only img-blur and no-cam run the VLM again. The
// reference path (EvalOptions::reference_path) runs one loader pass per
// ablation with the ablation applied in the data pipeline, as training-time
// transforms would; the tests check that both give the same predictions.
struct Run {
  const EvalOptions& options;
  const policy::PolicyState& state;
  policy::PolicyModel& model;
  const text::Tokenizer& tokenizer;
  const data::Dataset& dataset;
  std::shared_ptr<const NormStats> stats;
  uint64_t seed = 0;
  int64_t samples = 0;  // samples per ablation
  int image_width = 0, image_height = 0;
  Progress* progress = nullptr;
  policy::BevAttentionProbe* probe = nullptr;  // attached to the expert while `full` is solved

  // emit() with the probe attached for `full`: the diagnostics read the unablated model.
  void emit_probed(const std::string& ablation, const policy::ExpertContext& context, const data::Batch& batch,
                   const torch::Tensor& truth, int64_t position, int64_t count,
                   std::vector<PredictionRecord>* records) const {
    model->expert->probe = ablation == "full" ? probe : nullptr;
    try {
      emit(ablation, context, batch, truth, position, count, records);
    } catch (...) {
      model->expert->probe = nullptr;
      throw;
    }
    model->expert->probe = nullptr;
  }

  data::LoaderOptions loader_options() const {
    data::LoaderOptions lo;
    lo.split = options.split;
    lo.batch_size = options.batch_size > 0 ? options.batch_size : static_cast<int>(state.config.train.batch_size);
    lo.workers = options.workers;
    lo.shuffle = false;
    lo.drop_last = false;
    lo.with_lidar = model->kind == policy::ModelKind::SensVLA;
    lo.seed = seed;
    lo.transforms.image_width = image_width;
    lo.transforms.image_height = image_height;
    lo.stride = options.stride;
    return lo;
  }

  // Solves every draw from `context` and appends the first `count` samples' records.
  void emit(const std::string& ablation, const policy::ExpertContext& context, const data::Batch& batch,
            const torch::Tensor& truth, int64_t position, int64_t count, std::vector<PredictionRecord>* records) const {
    const int64_t steps = state.config.data.chunk_length;
    for (int k = 0; k < options.draws; ++k) {
      std::vector<torch::Tensor> noise;
      for (int64_t i = 0; i < batch.size(); ++i) noise.push_back(sample_noise(seed, position + i, k, steps));
      auto z = model->solve(context, torch::stack(noise)).to(torch::kCPU, torch::kFloat32).contiguous();
      denormalize(stats->action, z.data_ptr<float>(), z.numel() / kActionDim);
      for (int64_t i = 0; i < count; ++i) {
        PredictionRecord r;
        r.sample = sample_id(batch.sequences[i], batch.t0_ns[i]);
        r.sequence = batch.sequences[i];
        r.task_group = batch.task_groups[i];
        r.ablation = ablation;
        r.draw = k;
        r.phase = phase_of_prompt(batch.prompts[i]);
        r.predicted = to_chunk(z.data_ptr<float>() + i * steps * kActionDim);
        r.ground_truth = to_chunk(truth.data_ptr<float>() + i * steps * kActionDim);
        records->push_back(std::move(r));
      }
    }
    if (progress) progress->advance(count);
  }

  torch::Tensor physical_truth(const data::Batch& batch) const {
    auto truth = batch.actions.to(torch::kFloat32).contiguous().clone();  // [B, A, 6] z-space
    denormalize(stats->action, truth.data_ptr<float>(), truth.numel() / kActionDim);
    return truth;
  }

  // The full context with the VLM part recomputed from `in` (BEV tokens kept).
  policy::ExpertContext with_context_of(const policy::ModelInput& in, const policy::ExpertContext& full) const {
    policy::ExpertContext ctx = model->encode_context(in);
    ctx.bev = full.bev;
    ctx.bev_mask = full.bev_mask;
    return ctx;
  }

  void all_ablations_at_once(const std::vector<std::string>& ablations, std::vector<PredictionRecord>* records) const {
    data::Loader loader(dataset, stats, loader_options());
    const auto& vc = model->vlm->config;
    int64_t position = 0;
    std::map<std::string, std::vector<PredictionRecord>> by_ablation;
    for (std::optional<data::Batch> batch; position < samples && (batch = loader.next());) {
      const int64_t count = std::min<int64_t>(batch->size(), samples - position);
      const auto truth = physical_truth(*batch);
      policy::ModelInput in = policy::model_input(*batch, tokenizer, *model);
      const policy::ExpertContext full = model->encode(in);
      const int64_t b = batch->size(), tc = full.context.size(1);
      const int64_t th = model->history->tokens();
      for (const auto& name : ablations) {
        auto& out = by_ablation[name];
        if (name == "full") {
          emit_probed(name, full, *batch, truth, position, count, &out);
        } else if (name == "no-bev") {
          policy::ExpertContext ctx = full;
          ctx.bev_mask = torch::zeros({b, full.bev.size(1)}, torch::TensorOptions(full.bev.device()).dtype(torch::kBool));
          emit(name, ctx, *batch, truth, position, count, &out);
        } else if (name == "no-state-hist") {
          policy::ExpertContext ctx = full;
          ctx.context_mask = full.context_mask.clone();
          ctx.context_mask.narrow(1, tc - th, th).fill_(false);  // the history tokens come last
          emit(name, ctx, *batch, truth, position, count, &out);
        } else if (name == "no-cam") {
          policy::ModelInput stripped = in;
          policy::apply_ablation(stripped, policy::parse_ablation("no-cam"), vc);
          emit(name, with_context_of(stripped, full), *batch, truth, position, count, &out);
        } else if (name == "img-blur") {
          data::Batch blurred = *batch;
          blur_batch(blurred, options.blur_sigma);
          emit(name, with_context_of(policy::model_input(blurred, tokenizer, *model), full), *batch, truth, position,
               count, &out);
        }
      }
      position += count;
    }
    for (const auto& name : ablations)
      for (auto& r : by_ablation[name]) records->push_back(std::move(r));
  }

  void one_ablation(const std::string& name, std::vector<PredictionRecord>* records) const {
    data::LoaderOptions lo = loader_options();
    policy::Ablation mask;
    if (name == "img-blur") {
      lo.transforms.blur_sigma = options.blur_sigma;
    } else {
      mask = policy::parse_ablation(name);
      lo.transforms.no_cam = mask.no_cam;
      lo.transforms.no_state_hist = mask.no_state_hist;
    }
    data::Loader loader(dataset, stats, lo);
    int64_t position = 0;
    for (std::optional<data::Batch> batch; position < samples && (batch = loader.next());) {
      const int64_t count = std::min<int64_t>(batch->size(), samples - position);
      policy::ModelInput in = policy::model_input(*batch, tokenizer, *model);
      policy::apply_ablation(in, mask, model->vlm->config);
      emit_probed(name, model->encode(in), *batch, physical_truth(*batch), position, count, records);
      position += count;
    }
  }
};

// diagnostics.layers: per expert cross layer (1..) its source, tanh(g) of
// its gate (bev layers; null otherwise) and the share of the `full`
// ablation's cross-attention mass on BEV keys (0 for vlm layers, 1 for bev
// layers by construction; null when the layer attended nothing).
nlohmann::json layer_diagnostics(policy::PolicyModel& model, const policy::BevAttentionProbe& probe) {
  std::map<int, double> gates;
  for (const auto& [layer, value] : model->expert->gate_values()) gates[layer] = value;
  const std::vector<double> share = probe.share();
  nlohmann::json layers = nlohmann::json::array();
  for (size_t i = 1; i < model->expert->layers->size(); ++i) {
    const auto* layer = model->expert->layers->ptr(i)->as<policy::ExpertLayerImpl>();
    nlohmann::json j = {{"layer", i}, {"source", policy::cross_source_name(layer->source)}};
    j["gate"] = gates.count(int(i)) ? nlohmann::json(gates[int(i)]) : nlohmann::json(nullptr);
    const bool measured = i - 1 < share.size() && std::isfinite(share[i - 1]);
    j["bev_attention_share"] = measured ? nlohmann::json(share[i - 1]) : nlohmann::json(nullptr);
    layers.push_back(std::move(j));
  }
  return layers;
}

nlohmann::json only_ablations(const nlohmann::json& metrics, const char* key) {
  nlohmann::json j = metrics;
  j["ablations"] = metrics.at(key);
  return j;
}

}  // namespace

void write_eval_files(const nlohmann::json& metrics, const std::string& dir) {
  const std::string name = metrics.value("model", std::string("model"));
  ModelMetrics m{name, dir + "/metrics.json", &metrics};
  std::ostringstream md;
  md << "# Evaluation: " << name << "\n\n"
     << "- checkpoint: `" << metrics.value("checkpoint", std::string()) << "`\n"
     << "- data: `" << metrics.value("data", std::string()) << "` (" << metrics.value("scored_split", std::string("test"))
     << " split: " << metrics.value("scored_sequences", nlohmann::json::array()).size() << " sequences, "
     << metrics.value("samples", int64_t{0}) << " samples)\n"
     << "- noise seed " << metrics.value("seed", int64_t{0}) << ", " << metrics.value("draws", 1)
     << " draw(s) per sample; the tables score draw 0, the chunk the controller executes; img-blur sigma "
     << metrics.value("blur_sigma", 0.0) << " px\n\n"
     << "## Table I — physical RMSE by task group (full)\n\n"
     << table1_markdown({m}) << "\n"
     << "## Table II — robustness ablations (Agg = mean z-space RMSE, Δ× = Agg / Agg(full))\n\n"
     << table2_markdown({m}) << "\n"
     << "## RMSE per horizon step (full, aggregate)\n\n"
     << per_step_markdown(m) << "\n"
     << diagnostics_markdown({m});
  if (metrics.contains("draw_mean")) {
    const auto mean = only_ablations(metrics, "draw_mean");
    ModelMetrics b{name + " mean of " + std::to_string(metrics.value("draws", 1)), m.source, &mean};
    md << "## Mean of " << metrics.value("draws", 1) << " draws (one chunk per sample: the element-wise mean)\n\n"
       << table1_markdown({m, b}) << "\n" << table2_markdown({m, b}) << "\n";
  }
  if (metrics.contains("best_of_k")) {
    const auto best = only_ablations(metrics, "best_of_k");
    ModelMetrics b{name + " best-of-" + std::to_string(metrics.value("draws", 1)), m.source, &best};
    md << "## Best of " << metrics.value("draws", 1) << " draws (an oracle: picked against the truth)\n\n" << table1_markdown({b}) << "\n" << table2_markdown({b}) << "\n";
  }
  write_file_atomic(dir + "/report.md", md.str());
  write_file_atomic(dir + "/table1.csv", table1_csv(m));
  write_file_atomic(dir + "/table2.csv", table2_csv(m));
  write_file_atomic(dir + "/per_step.csv", per_step_csv(m));
  write_file_atomic(dir + "/metrics.json", metrics.dump(2) + "\n");
}

nlohmann::json evaluate(const EvalOptions& options) {
  Stopwatch watch;
  if (options.out_dir.empty()) throw_bad_input("--out: an output directory is required");
  if (options.stride < 1) throw_bad_input("--stride: " + std::to_string(options.stride) + ", expected at least 1");
  if (options.draws < 1) throw_bad_input("--draws: " + std::to_string(options.draws) + ", expected at least 1 draw per sample");
  if (!(options.blur_sigma > 0)) throw_bad_input("--blur-sigma: expected a positive number of pixels");
  if (options.ablations.empty()) throw_bad_input("--ablations: expected at least one of full,img-blur,no-state-hist,no-bev,no-cam");
  for (const auto& a : options.ablations) {
    if (std::find(all_ablations().begin(), all_ablations().end(), a) == all_ablations().end())
      throw_bad_input("--ablations: unknown ablation \"" + a + "\", expected full,img-blur,no-state-hist,no-bev,no-cam");
  }
  if (options.threads > 0) torch::set_num_threads(options.threads);

  const policy::PolicyState state = policy::read_policy_state(options.checkpoint_dir);
  const auto& config = state.config;
  const std::string tokenizer_path = (fs::path(state.vlm_dir) / "tokenizer.json").string();
  if (!fs::exists(tokenizer_path)) throw_bad_input(tokenizer_path + ": missing (the VLM checkpoint's tokenizer)");
  auto tokenizer = text::Tokenizer::load(tokenizer_path);

  data::DatasetOptions dopt;
  dopt.dir = options.data_dir;
  dopt.config = config.data;
  dopt.split_file = options.split_file;
  dopt.quiet = options.quiet;
  data::Dataset dataset(dopt);
  const std::string scored = data::split_name(options.split);
  const nlohmann::json index = dataset.report();
  const int64_t split_samples = static_cast<int64_t>(dataset.samples(options.split).size());
  if (split_samples == 0) {
    const bool none = index["sequences_by_split"][scored].get<int64_t>() == 0;
    throw_bad_input(options.data_dir + ": no usable " + scored + " samples (" +
                    (none ? "the split has no " + scored + " sequences: a split file without \"" + scored +
                                "\", data.test_fraction 0 or too few recordings; pass --on val to score validation"
                          : "see `sensvla index` for the discard report") +
                    ")");
  }
  std::string stats_note = "equal to the data's training split";
  if (!dataset.samples(data::Split::Train).empty()) {
    const NormStats data_stats = dataset.compute_stats();
    const std::string diff = policy::norm_stats_difference(state.stats, data_stats);
    if (!diff.empty()) {
      if (!options.allow_other_data) {
        throw_bad_input(options.checkpoint_dir + "/state.json: " + diff +
                        " (the checkpoint was trained on other data or another split; pass --allow-other-data to evaluate anyway)");
      }
      stats_note = "differ from the data's training split (" + diff + "); the checkpoint's are used";
    }
  } else if (!options.allow_other_data) {
    throw_bad_input(options.data_dir + ": no training split to check the checkpoint's statistics against; pass --allow-other-data");
  }

  const torch::Device device(options.device);
  policy::PolicyModel model = policy::load_policy_model(state, device);
  model->eval();
  const auto stats = std::make_shared<const NormStats>(state.stats);
  const nlohmann::json trainer = state.json.value("trainer", nlohmann::json::object());

  std::vector<std::string> ablations;
  for (const auto& a : options.ablations)
    if (!(a == "no-bev" && model->kind == policy::ModelKind::Baseline)) ablations.push_back(a);

  Run run{options, state, model, *tokenizer, dataset, stats};
  policy::BevAttentionProbe probe;
  run.probe = &probe;
  run.seed = static_cast<uint64_t>(options.seed >= 0 ? options.seed : config.flow.noise_seed);
  const int64_t strided = (split_samples + options.stride - 1) / options.stride;
  run.samples = options.max_samples > 0 ? std::min(options.max_samples, strided) : strided;
  run.image_width = static_cast<int>(json_int(trainer, "image_width"));
  run.image_height = static_cast<int>(json_int(trainer, "image_height"));

  std::vector<PredictionRecord> records;
  {
    c10::InferenceMode inference;
    ProgressOptions po;
    po.unit = "samples";
    po.quiet = options.quiet;
    Progress progress("eval " + std::string(policy::model_kind_name(model->kind)),
                      run.samples * static_cast<int64_t>(ablations.size()), po);
    run.progress = &progress;
    if (options.reference_path) {
      for (const auto& a : ablations) {
        progress.set_postfix(a);
        run.one_ablation(a, &records);
      }
    } else {
      run.all_ablations_at_once(ablations, &records);
    }
    progress.finish();
  }

  const EvalMetrics metrics = compute_metrics(records, state.stats.action);
  nlohmann::json doc = metrics_to_json(metrics);
  doc["diagnostics"]["layers"] = layer_diagnostics(model, probe);
  doc["diagnostics"]["attention_measured_on"] = "full ablation, every flow step of every draw, mean over (sample, head, query)";
  doc["model"] = policy::model_kind_name(model->kind);
  doc["checkpoint"] = abs_path(options.checkpoint_dir);
  doc["data"] = abs_path(options.data_dir);
  doc["split"] = options.split_file.empty() ? "hash split (data.split_seed " + std::to_string(config.data.split_seed) + ")"
                                      : abs_path(options.split_file);
  doc["scored_split"] = scored;
  doc["sequences"] = index["sequences_by_split"];
  nlohmann::json scored_sequences = nlohmann::json::array();
  for (size_t i = 0; i < dataset.sequences().size(); ++i)
    if (dataset.split_of(static_cast<int>(i)) == options.split) scored_sequences.push_back(dataset.sequences()[i].name);
  doc["scored_sequences"] = scored_sequences;
  doc["config"] = config.name;
  doc["seed"] = run.seed;
  doc["draws"] = options.draws;
  doc["samples"] = run.samples;
  doc["split_samples"] = split_samples;
  doc["action_std"] = state.stats.action.std;
  doc["stride"] = options.stride;
  doc["blur_sigma"] = options.blur_sigma;
  doc["image_size"] = {run.image_width, run.image_height};
  doc["norm_stats"] = stats_note;
  doc["seconds"] = watch.seconds();
  doc["out"] = abs_path(options.out_dir);

  replace_dir_atomic(options.out_dir, [&](const std::string& staging) {
    write_eval_files(doc, staging);
    if (options.save_predictions) {
      std::ostringstream lines;
      for (const auto& r : records) lines << record_to_json(r).dump() << "\n";
      write_file_atomic(staging + "/predictions.jsonl", lines.str());
    }
  });
  return doc;
}

}  // namespace sensvla::eval

// The training loop (see trainer.h). Structure: Trainer::setup builds the
// dataset, statistics, model and optimizer; train_step does one optimizer
// step over grad_accum batches; evaluate runs validation with the EMA
// weights; save_checkpoint / resume write and read RUN_DIR.
#include "train/trainer.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <memory>
#include <optional>
#include <sstream>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "core/atomic_file.h"
#include "core/device.h"
#include "core/error.h"
#include "core/log.h"
#include "core/progress.h"
#include "core/safetensors.h"
#include "core/splitmix.h"
#include "core/timer.h"
#include "core/torch_compat.h"
#include "data/dataset.h"
#include "data/loader.h"
#include "policy/batch_input.h"
#include "policy/checkpoint.h"
#include "policy/flow.h"
#include "policy/model.h"
#include "text/tokenizer.h"
#include "train/adamw.h"
#include "train/checkpoint_dir.h"
#include "train/distributed.h"
#include "train/encoder_cache.h"
#include "train/ema.h"
#include "train/lr_schedule.h"
#include "train/metrics_log.h"
#include "viz/plot.h"

namespace sensvla::train {
namespace fs = std::filesystem;

namespace {

// SPEC §6 groups: LoRA; the BEV resampler (latents and its attention
// layers); everything else trainable (expert, BEV heads = projection and
// positional embedding, context projection, history encoder, state MLP).
std::string group_of(const std::string& name) {
  if (name.find("lora_") != std::string::npos) return "lora";
  if (name.rfind("bev_tokenizer.", 0) == 0) {
    const std::string rest = name.substr(14);
    if (rest.rfind("latents", 0) == 0 || rest.rfind("layers.", 0) == 0 || rest.rfind("norm_out.", 0) == 0)
      return "bev_resampler";
  }
  return "expert";
}

std::vector<ParamGroup> make_groups(policy::PolicyModelImpl& model, const TrainConfig& t) {
  std::map<std::string, ParamGroup> by_name = {{"expert", {"expert", t.lr_expert, t.weight_decay, {}, {}}},
                                               {"bev_resampler", {"bev_resampler", t.lr_bev_resampler, t.weight_decay, {}, {}}},
                                               {"lora", {"lora", t.lr_lora, t.weight_decay, {}, {}}}};
  for (auto& [name, p] : model.policy_parameters()) {
    auto& g = by_name.at(group_of(name));
    g.names.push_back(name);
    g.params.push_back(p);
  }
  std::vector<ParamGroup> groups;
  for (const char* n : {"expert", "bev_resampler", "lora"})
    if (!by_name.at(n).params.empty()) groups.push_back(std::move(by_name.at(n)));
  return groups;
}

// `ema/<name>` -> `<name>` (the policy checkpoint's EMA naming).
std::vector<std::pair<std::string, torch::Tensor>> ema_for_checkpoint(const Ema& ema) {
  std::vector<std::pair<std::string, torch::Tensor>> out;
  for (auto& [k, v] : ema.state_tensors()) out.emplace_back(k.substr(4), v);
  return out;
}

// The random draws of one training sample (flow time, flow noise, BEV
// token dropout) come from a generator seeded by (seed, epoch, the
// sample's position in the epoch over all ranks), so a sample draws the
// same values whatever the batch size, the gradient accumulation or the
// number of ranks: 2 x 8 accumulated equals one batch of 16, and two
// ranks of 8 equal one process of 16 (core/splitmix.h's sample_seed, of
// the seed salted with "train" so these draws are not the loader's).
at::Generator sample_generator(int64_t seed, int64_t epoch, uint64_t global_position) {
  const uint64_t train_seed = splitmix64(static_cast<uint64_t>(seed) ^ 0x747261696eull);  // "train"
  return at::detail::createCPUGenerator(sample_seed(train_seed, epoch, global_position));
}

std::string abs_path(const std::string& p) { return p.empty() ? p : fs::absolute(p).lexically_normal().string(); }

struct Validation {
  double flow_loss = 0;
  std::array<double, kActionDim> rmse_z{};
  double agg_z = 0;
  int64_t samples = 0;
};

class Trainer {
 public:
  explicit Trainer(const TrainOptions& o) : options_(o), config_(o.config) {}

  nlohmann::json run();

 private:
  void setup();
  void resume();
  double train_step(int64_t* samples);
  Validation evaluate();
  void save_checkpoint(const Validation* validation);
  void write_loss_png() const;
  void set_lora_frozen(bool frozen);
  nlohmann::json lora_json() const;
  std::unique_ptr<data::Loader> make_loader(data::Split split, data::LoaderPosition position, int64_t stride = 1) const;
  int64_t val_stride() const;
  // The batch as the model's input, with cached encoder outputs filled in.
  policy::ModelInput prepare(const data::Batch& batch);
  bool rank0() const { return !dp_ || dp_->rank() == 0; }

  TrainOptions options_;
  Config config_;
  policy::ModelKind kind_ = policy::ModelKind::SensVLA;
  std::unique_ptr<data::Dataset> dataset_;
  std::shared_ptr<NormStats> stats_;
  std::unique_ptr<text::Tokenizer> tokenizer_;
  policy::PolicyModel model_{nullptr};
  std::unique_ptr<AdamW> optimizer_;
  std::unique_ptr<Ema> ema_;
  std::unique_ptr<DataParallel> dp_;
  std::unique_ptr<MetricsLog> metrics_;
  std::unique_ptr<data::Loader> loader_;
  std::unique_ptr<EncoderCache> cache_;
  torch::Device device_{torch::kCPU};
  bool autocast_ = false;  // bf16 autocast around every forward pass
  std::vector<torch::Tensor> trainable_;
  LrSchedule schedule_;
  int64_t steps_per_epoch_ = 1, total_steps_ = 1, step_ = 0;
  int64_t lora_frozen_steps_ = 0;  // optimizer steps 1..N train without LoRA (lora_frozen_steps())
  double best_val_ = std::numeric_limits<double>::infinity();
  std::vector<double> loss_steps_, losses_, val_steps_, val_losses_;
};

int64_t Trainer::val_stride() const {
  if (options_.val_batches <= 0) return 1;
  const auto total = static_cast<int64_t>(dataset_->samples(data::Split::Val).size());
  return std::max<int64_t>(1, total / (options_.val_batches * config_.train.batch_size));
}

std::unique_ptr<data::Loader> Trainer::make_loader(data::Split split, data::LoaderPosition position, int64_t stride) const {
  data::LoaderOptions lo;
  lo.stride = stride;
  lo.split = split;
  lo.batch_size = config_.train.batch_size;
  lo.workers = options_.workers;
  lo.shuffle = split == data::Split::Train;
  lo.seed = static_cast<uint64_t>(config_.train.seed);
  lo.rank = split == data::Split::Train && dp_ ? dp_->rank() : 0;
  lo.world_size = split == data::Split::Train && dp_ ? dp_->world_size() : 1;
  lo.drop_last = split == data::Split::Train;
  lo.with_lidar = kind_ == policy::ModelKind::SensVLA;
  if (lo.with_lidar && cache_) {  // every map cached: the loader need not read the lidar
    std::vector<std::string> ids;
    const auto& refs = dataset_->samples(split);
    for (size_t i = 0; i < refs.size(); i += static_cast<size_t>(std::max<int64_t>(1, stride)))
      ids.push_back(cache_sample_id(dataset_->sequences()[static_cast<size_t>(refs[i].sequence)].name, refs[i].t0));
    lo.with_lidar = !cache_->has_all_bev(ids);
  }
  lo.transforms.image_width = options_.image_width;
  lo.transforms.image_height = options_.image_height;
  if (split == data::Split::Train) {
    lo.transforms.history_step_dropout = config_.train.history_step_dropout;
    lo.transforms.history_full_dropout = config_.train.history_full_dropout;
  }
  return std::make_unique<data::Loader>(*dataset_, stats_, lo, position);
}

void Trainer::setup() {
  if (options_.save_every < 0)
    throw_bad_input("--save-every: " + std::to_string(options_.save_every) + ", expected 0 (off) or a step count");
  kind_ = policy::parse_model_kind(options_.model);
  if (options_.threads > 0) torch::set_num_threads(options_.threads);
  device_ = parse_device(options_.device, "--device", /*allow_auto=*/true);
  autocast_ = config_.train.bf16;
  DistEnv env = dist_env_from_environment();
  if (env.enabled()) {
    // One GPU per local rank, as torchrun lays them out.
    if (device_.is_cuda()) device_ = torch::Device(torch::kCUDA, env.rank % std::max<int64_t>(1, torch::cuda::device_count()));
    dp_ = std::make_unique<DataParallel>(env, device_);
  }
  const std::string vlm_dir = abs_path(options_.vlm_dir.empty() ? config_.vlm.checkpoint : options_.vlm_dir);
  if (vlm_dir.empty()) throw_bad_input("no VLM checkpoint: pass --vlm DIR or set vlm.checkpoint in the config");
  config_.vlm.checkpoint = vlm_dir;
  if (kind_ == policy::ModelKind::SensVLA && options_.bev_encoder_dir.empty())
    throw_bad_input("--bev-encoder DIR is required for the sensvla model (the frozen PointPillars encoder)");
  const std::string tokenizer_path = vlm_dir + "/tokenizer.json";
  if (!fs::exists(tokenizer_path)) throw_bad_input(tokenizer_path + ": missing (the VLM checkpoint's tokenizer)");
  tokenizer_ = text::Tokenizer::load(tokenizer_path);

  data::DatasetOptions dopt;
  dopt.dir = options_.data_dir;
  dopt.config = config_.data;
  dopt.quiet = options_.quiet;
  dopt.split_file = options_.split_file;
  dataset_ = std::make_unique<data::Dataset>(dopt);
  if (dataset_->samples(data::Split::Train).empty())
    throw_bad_input(options_.data_dir + ": no usable training samples (see `sensvla index --data " +
                    options_.data_dir + "`)");
  stats_ = std::make_shared<NormStats>(dataset_->compute_stats());

  torch::manual_seed(static_cast<uint64_t>(config_.train.seed));
  model_ = policy::build_policy_model(config_, kind_, device_, vlm_dir, abs_path(options_.bev_encoder_dir));
  model_->train();
  if (model_->bev_encoder) model_->bev_encoder->eval();  // frozen: BatchNorm keeps its statistics
  if (options_.cache_encoders) {
    EncoderCacheOptions co;
    co.root = options_.cache_dir.empty() ? options_.run_dir + "/cache" : options_.cache_dir;
    co.image_width = options_.image_width;
    co.image_height = options_.image_height;
    co.autocast_bf16 = autocast_;
    cache_ = std::make_unique<EncoderCache>(*model_, co);
  }
  optimizer_ = std::make_unique<AdamW>(make_groups(*model_, config_.train));
  std::vector<std::string> names;
  for (const auto& g : optimizer_->groups()) {
    names.insert(names.end(), g.names.begin(), g.names.end());
    trainable_.insert(trainable_.end(), g.params.begin(), g.params.end());
  }
  ema_ = std::make_unique<Ema>(names, trainable_, config_.train.ema_decay);
  if (dp_) dp_->broadcast(trainable_);

  const int64_t world = dp_ ? dp_->world_size() : 1;
  const int64_t batches = make_loader(data::Split::Train, {})->batches_per_epoch();
  if (batches < config_.train.grad_accum)
    throw_bad_input(options_.data_dir + ": " + std::to_string(batches) + " training batches per epoch (rank share of " +
                    std::to_string(world) + "), fewer than grad_accum = " + std::to_string(config_.train.grad_accum));
  steps_per_epoch_ = batches / config_.train.grad_accum;
  total_steps_ = steps_per_epoch_ * config_.train.epochs;
  if (options_.max_steps > 0) total_steps_ = std::min(total_steps_, options_.max_steps);
  schedule_ = {total_steps_, config_.train.warmup_fraction};
  lora_frozen_steps_ = lora_frozen_steps(config_.train.lora_freeze_share, total_steps_);
}

nlohmann::json Trainer::lora_json() const {
  const auto& groups = optimizer_->groups();
  const bool has_lora = std::any_of(groups.begin(), groups.end(), [](const ParamGroup& g) { return g.name == "lora"; });
  const int64_t trained = has_lora ? total_steps_ - lora_frozen_steps_ : 0;
  return {{"frozen_steps", has_lora ? lora_frozen_steps_ : total_steps_},
          {"trained_steps", trained},
          {"first_trained_step", trained > 0 ? nlohmann::json(lora_frozen_steps_ + 1) : nlohmann::json()},
          {"total_steps", total_steps_}};
}

policy::ModelInput Trainer::prepare(const data::Batch& batch) {
  policy::ModelInput in = policy::model_input(batch, *tokenizer_, *model_);
  if (cache_) {
    std::vector<std::string> ids;
    for (int64_t i = 0; i < batch.size(); ++i)
      ids.push_back(cache_sample_id(batch.sequences[static_cast<size_t>(i)], batch.t0_ns[static_cast<size_t>(i)]));
    cache_->apply(in, ids);
  }
  return in;
}

void Trainer::set_lora_frozen(bool frozen) {
  for (const auto& g : optimizer_->groups()) {
    if (g.name != "lora" || optimizer_->frozen("lora") == frozen) continue;
    optimizer_->set_frozen("lora", frozen);
    for (const auto& p : g.params) p.requires_grad_(!frozen);
  }
}

double Trainer::train_step(int64_t* samples) {
  // Reseed per step: the same step draws the same dropout and flow noise
  // whether or not the run was resumed in between.
  torch::manual_seed(static_cast<uint64_t>(config_.train.seed) * 1000003ull + static_cast<uint64_t>(step_));
  const int accum = config_.train.grad_accum;
  double loss_sum = 0;
  for (int micro = 0; micro < accum; ++micro) {
    std::optional<data::Batch> batch = loader_->next();
    if (!batch) throw_internal("training loader ran out of batches inside an epoch");
    torch::Tensor loss;
    {
      compat::AutocastGuard autocast(device_, autocast_);
      policy::ModelInput in = prepare(*batch);
      const bool bev_dropout = kind_ == policy::ModelKind::SensVLA && config_.bev.token_dropout > 0;
      const int64_t world = dp_ ? dp_->world_size() : 1, rank = dp_ ? dp_->rank() : 0;
      std::vector<torch::Tensor> t, x_t, u, keep;
      auto actions = batch->actions.to(torch::kFloat32);
      for (int64_t j = 0; j < batch->size(); ++j) {
        const int64_t local = batch->index * config_.train.batch_size + j;  // the loader's position in this rank's shard
        auto gen = sample_generator(config_.train.seed, batch->epoch, static_cast<uint64_t>(local * world + rank));
        auto f = policy::make_flow_targets(actions.narrow(0, j, 1), config_.flow.beta_a, config_.flow.beta_b, gen);
        t.push_back(f.t);
        x_t.push_back(f.x_t);
        u.push_back(f.u);
        if (bev_dropout)
          keep.push_back(at::rand({1, int64_t{config_.bev.tokens}}, gen, torch::TensorOptions().dtype(torch::kFloat32)) >=
                         config_.bev.token_dropout);
      }
      if (bev_dropout) in.bev_keep = torch::cat(keep);
      policy::FlowTargets targets{torch::cat(t), torch::cat(x_t), torch::cat(u)};
      loss = model_->loss(in, targets).to(torch::kFloat32) / double(accum);
    }
    loss.backward();
    loss_sum += loss.item<double>();
    *samples += batch->size();
  }
  if (dp_) {
    dp_->average_gradients(trainable_);
    loss_sum = dp_->sum(loss_sum) / dp_->world_size();
  }
  return loss_sum;
}

Validation Trainer::evaluate() {
  Validation v;
  ema_->swap();
  model_->eval();
  {
    torch::NoGradGuard no_grad;
    // A limited validation (--val-batches) takes every k-th sample, so it
    // spreads over the whole split instead of its first sequence's start.
    auto loader = make_loader(data::Split::Val, {}, val_stride());
    std::array<double, kActionDim> se{};
    int64_t batches = 0;
    for (std::optional<data::Batch> batch; (batch = loader->next());) {
      if (options_.val_batches > 0 && batches >= options_.val_batches) break;
      compat::AutocastGuard autocast(device_, autocast_);
      policy::ModelInput in = prepare(*batch);
      auto actions = batch->actions.to(device_);
      // Fixed noise per validation batch: the figure moves only when the weights do.
      // (drawn on the CPU, so the figure is the same on every device)
      auto gen = at::detail::createCPUGenerator(static_cast<uint64_t>(config_.flow.noise_seed) + uint64_t(batches));
      auto cpu_actions = batch->actions.to(torch::kFloat32);
      auto targets = policy::make_flow_targets(cpu_actions, config_.flow.beta_a, config_.flow.beta_b, gen);
      v.flow_loss += model_->loss(in, targets).item<double>() * double(batch->size());
      auto noise = at::normal(0.0, 1.0, cpu_actions.sizes(), gen, cpu_actions.options()).to(device_);
      auto err = (model_->sample(in, noise).to(torch::kFloat32) - actions).pow(2).sum(at::IntArrayRef({0, 1}));  // [6]
      for (int d = 0; d < kActionDim; ++d) se[d] += err[d].item<double>();
      v.samples += batch->size();
      ++batches;
    }
    if (v.samples > 0) {
      v.flow_loss /= double(v.samples);
      for (int d = 0; d < kActionDim; ++d) v.rmse_z[d] = std::sqrt(se[d] / double(v.samples * config_.data.chunk_length));
      v.agg_z = agg_z(v.rmse_z);  // the evaluation's Agg (core/norm_stats.h)
    }
  }
  ema_->swap();
  model_->train();
  if (model_->bev_encoder) model_->bev_encoder->eval();
  return v;
}

void Trainer::save_checkpoint(const Validation* validation) {
  if (!rank0()) return;
  const auto position = loader_->position();
  nlohmann::json trainer = {{"step", step_},
                            {"total_steps", total_steps_},
                            {"steps_per_epoch", steps_per_epoch_},
                            {"image_width", options_.image_width},
                            {"image_height", options_.image_height},
                            {"loader", {{"epoch", position.epoch}, {"batch", position.batch}}},
                            {"optimizer", optimizer_->state_json()},
                            {"ema_updates", ema_->updates()},
                            {"best_val_agg_z", std::isfinite(best_val_) ? nlohmann::json(best_val_) : nlohmann::json()},
                            {"schedule", {{"total_steps", schedule_.total_steps}, {"warmup_fraction", schedule_.warmup_fraction}}},
                            {"lora", lora_json()}};
  const std::string name = "step-" + std::to_string(step_);
  write_checkpoint_dir(options_.run_dir, name, [&](const std::string& staging) {
    policy::SaveOptions so;
    so.ema = ema_for_checkpoint(*ema_);
    so.bev_encoder_dir = abs_path(options_.bev_encoder_dir);
    so.extra = {{"trainer", trainer}};
    policy::save_policy_checkpoint(model_, *stats_, staging, so);
    std::vector<NamedTensor> tensors;
    for (auto& [k, v] : optimizer_->state_tensors()) tensors.push_back({k, v.contiguous()});
    save_safetensors(staging + "/optimizer.safetensors", tensors);
  });
  copy_checkpoint_dir(options_.run_dir, name, "last");
  if (validation != nullptr && validation->samples > 0 && validation->agg_z < best_val_) {
    best_val_ = validation->agg_z;
    copy_checkpoint_dir(options_.run_dir, name, "best");
  }
  prune_step_checkpoints(options_.run_dir, config_.train.keep_last);
}

void Trainer::resume() {
  recover_checkpoints(options_.run_dir);
  const std::string last = options_.run_dir + "/last";
  if (!fs::exists(last + "/state.json")) throw_bad_input(last + ": no checkpoint to resume from");
  policy::PolicyState state = policy::read_policy_state(last);
  const std::string diff = config_difference(state.config, config_, "checkpoint", "now");
  if (!diff.empty()) throw_bad_input(last + "/state.json: config differs from the run's (" + diff + ")");
  if (policy::model_kind_name(state.kind) != std::string(policy::model_kind_name(kind_)))
    throw_bad_input(last + "/state.json: the run trains '" + policy::model_kind_name(state.kind) + "', not '" +
                    options_.model + "'");
  const auto& t = state.json.at("trainer");
  *stats_ = state.stats;
  policy::load_policy_weights(model_, last + "/weights.safetensors", /*prefer_ema=*/false);
  auto weights = SafetensorsFile::open(last + "/weights.safetensors");
  std::map<std::string, torch::Tensor> ema;
  for (const auto& n : weights->names())
    if (n.rfind("ema.", 0) == 0) ema["ema/" + n.substr(4)] = weights->tensor(n);
  ema_->load_state(ema, t.at("ema_updates").get<int64_t>(), last + "/weights.safetensors");
  auto opt = SafetensorsFile::open(last + "/optimizer.safetensors");
  std::map<std::string, torch::Tensor> opt_tensors;
  for (const auto& n : opt->names()) opt_tensors[n] = opt->tensor(n);
  optimizer_->load_state(opt_tensors, t.at("optimizer"), last + "/optimizer.safetensors");
  for (const auto& g : optimizer_->groups())
    for (const auto& p : g.params) p.requires_grad_(!optimizer_->frozen(g.name));
  step_ = t.at("step").get<int64_t>();
  // The run's length is part of the run: the schedule continues as saved.
  total_steps_ = t.at("total_steps").get<int64_t>();
  schedule_ = {total_steps_, t.at("schedule").at("warmup_fraction").get<double>()};
  lora_frozen_steps_ = lora_frozen_steps(config_.train.lora_freeze_share, total_steps_);
  if (!t.at("best_val_agg_z").is_null()) best_val_ = t.at("best_val_agg_z").get<double>();
  loader_ = make_loader(data::Split::Train,
                        {t.at("loader").at("epoch").get<int64_t>(), t.at("loader").at("batch").get<int64_t>()});
  SENSVLA_LOG(Info) << "resumed " << last << " at step " << step_;
}

void Trainer::write_loss_png() const {
  viz::Chart chart;
  chart.title = std::string("sensvla train: ") + options_.model;
  chart.x.label = "optimizer step";
  chart.y.label = "flow loss";
  chart.y.log = true;
  chart.series.push_back({"train", loss_steps_, losses_, viz::colors::kBlue, 1, false});
  chart.series.push_back({"validation (EMA)", val_steps_, val_losses_, viz::colors::kOrange, 2, true});
  viz::save_chart_png(chart, options_.run_dir + "/loss.png");
}

nlohmann::json Trainer::run() {
  Stopwatch clock;
  setup();
  fs::create_directories(options_.run_dir);
  if (options_.resume) {
    resume();
  } else {
    if (fs::exists(options_.run_dir + "/last")) {
      throw_bad_input(options_.run_dir + ": already holds a run (last/); pass --resume to continue it or choose another --out");
    }
    loader_ = make_loader(data::Split::Train, {});
  }
  if (rank0()) metrics_ = std::make_unique<MetricsLog>(options_.run_dir + "/metrics.jsonl", options_.resume ? step_ : -1);
  if (options_.resume && rank0()) {  // the curve so far, from the log
    std::istringstream in(read_file(options_.run_dir + "/metrics.jsonl"));
    for (std::string line; std::getline(in, line);) {
      auto j = nlohmann::json::parse(line, nullptr, false);
      if (j.is_discarded()) continue;
      if (j.contains("loss")) loss_steps_.push_back(j["step"].get<double>()), losses_.push_back(j["loss"].get<double>());
      if (j.contains("val_flow_loss"))
        val_steps_.push_back(j["step"].get<double>()), val_losses_.push_back(j["val_flow_loss"].get<double>());
    }
  }
  ProgressOptions po;
  po.unit = "step";
  po.quiet = options_.quiet || !rank0();
  Progress progress("train " + options_.model, total_steps_, po);
  progress.set(step_);
  double last_loss = 0;
  int64_t total_samples = 0;
  while (step_ < total_steps_ && (options_.stop_after <= 0 || step_ < options_.stop_after)) {
    const int64_t epoch = step_ / steps_per_epoch_;
    // An epoch is steps_per_epoch optimizer steps; batches left over when
    // the epoch's batch count is not a multiple of grad_accum are skipped.
    if (step_ % steps_per_epoch_ == 0 && (loader_->position().epoch != epoch || loader_->position().batch != 0)) {
      loader_ = make_loader(data::Split::Train, {epoch, 0});
    }
    set_lora_frozen(step_ < lora_frozen_steps_);
    Stopwatch step_clock;
    int64_t samples = 0;
    last_loss = train_step(&samples);
    if (options_.dump_gradients_step == step_ + 1 && rank0()) {
      std::vector<NamedTensor> grads;
      for (const auto& g : optimizer_->groups())
        for (size_t i = 0; i < g.params.size(); ++i)
          if (g.params[i].grad().defined()) grads.push_back({g.names[i], g.params[i].grad().to(torch::kCPU)});
      save_safetensors(options_.run_dir + "/gradients-step-" + std::to_string(step_ + 1) + ".safetensors", grads);
    }
    const double grad_norm = torch::nn::utils::clip_grad_norm_(trainable_, options_.grad_clip);
    const double factor = schedule_.factor(step_);
    optimizer_->step(factor);
    optimizer_->zero_grad();
    ema_->update();
    ++step_;
    total_samples += samples;
    const double rate = double(samples * (dp_ ? dp_->world_size() : 1)) / std::max(step_clock.seconds(), 1e-9);
    nlohmann::json lr = nlohmann::json::object();
    for (const auto& g : optimizer_->groups()) lr[g.name] = optimizer_->current_lr(g.name, factor);
    if (metrics_)
      metrics_->append({{"step", step_}, {"epoch", epoch}, {"loss", last_loss}, {"lr", lr}, {"grad_norm", grad_norm},
                        {"lora", lr.contains("lora") && !optimizer_->frozen("lora")}, {"samples_per_s", rate}});
    loss_steps_.push_back(double(step_));
    losses_.push_back(last_loss);
    char postfix[96];
    std::snprintf(postfix, sizeof postfix, "loss %.4f lr %.2e %.1f samples/s", last_loss, lr["expert"].get<double>(), rate);
    progress.set_postfix(postfix);
    progress.advance();

    const bool epoch_end = step_ % steps_per_epoch_ == 0 || step_ == total_steps_;
    const bool val_now = epoch_end || (options_.val_every > 0 && step_ % options_.val_every == 0);
    if (val_now) {
      Validation v = evaluate();
      if (metrics_) {
        nlohmann::json rmse = nlohmann::json::object();
        for (int d = 0; d < kActionDim; ++d) rmse[kActionNames[d]] = v.rmse_z[d];
        metrics_->append({{"step", step_}, {"epoch", epoch}, {"val_flow_loss", v.flow_loss}, {"val_rmse_z", rmse},
                          {"val_agg_z", v.agg_z}, {"val_samples", v.samples}});
      }
      val_steps_.push_back(double(step_));
      val_losses_.push_back(v.flow_loss);
      save_checkpoint(&v);
      if (rank0()) write_loss_png();
    } else if (options_.save_every > 0 && step_ % options_.save_every == 0) {
      save_checkpoint(nullptr);  // resumable, not a candidate for best/
    }
    if (dp_) dp_->barrier();
  }
  progress.finish();
  return {{"steps", step_},
          {"epochs", double(step_) / double(steps_per_epoch_)},
          {"final_loss", last_loss},
          {"best_val_agg_z", std::isfinite(best_val_) ? nlohmann::json(best_val_) : nlohmann::json()},
          {"run_dir", options_.run_dir},
          {"seconds", clock.seconds()},
          {"samples_per_s", double(total_samples) / std::max(clock.seconds(), 1e-9)},
          {"device", device_.str()},
          {"autocast", autocast_ ? "bf16" : "off"},
          {"lora", lora_json()},
          {"encoder_cache", cache_ ? nlohmann::json{{"dir", options_.cache_dir.empty() ? options_.run_dir + "/cache"
                                                                                      : options_.cache_dir},
                                                    {"hits", cache_->hits()},
                                                    {"misses", cache_->misses()},
                                                    {"bytes", cache_->bytes_on_disk()}}
                                   : nlohmann::json()}};
}

}  // namespace

nlohmann::json train(const TrainOptions& options) {
  Trainer trainer(options);
  return trainer.run();
}

}  // namespace sensvla::train

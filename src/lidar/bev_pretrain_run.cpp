// `sensvla pretrain-bev` from dataset to encoder directory (see bev_pretrain_run.h).
#include "lidar/bev_pretrain_run.h"

#include <torch/torch.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/log.h"
#include "core/progress.h"
#include "core/safetensors.h"
#include "core/timer.h"
#include "data/dataset.h"
#include "lidar/bev_pretrain_data.h"
#include "lidar/encoder_io.h"

namespace fs = std::filesystem;

namespace sensvla::lidar {
namespace {

void check_options(const PretrainBevOptions& options) {
  auto positive = [](int64_t v, const char* flag) {
    if (v <= 0) throw_bad_input(std::string(flag) + ": expected a positive count, got " + std::to_string(v));
  };
  positive(options.steps, "--steps");
  positive(options.batch, "--batch");
  positive(options.val_samples, "--val-samples");
  positive(options.bn_batches, "--bn-batches");
  positive(options.workers, "--workers");
  if (!(options.lr > 0) || !std::isfinite(options.lr))
    throw_bad_input("--lr: expected a positive learning rate, got " + std::to_string(options.lr));
  if (options.val_every < 0)
    throw_bad_input("--val-every: expected 0 (off) or a positive count, got " + std::to_string(options.val_every));
  if (options.checkpoint_every < 0)
    throw_bad_input("--checkpoint-every: expected 0 (never) or a positive count, got " + std::to_string(options.checkpoint_every));
  if (options.threads < 0)
    throw_bad_input("--threads: expected 0 (default) or a positive count, got " + std::to_string(options.threads));
  if (options.data_dir.empty()) throw_bad_input("--data: expected a dataset directory");
  if (options.out_dir.empty()) throw_bad_input("--out: expected an output directory");
}

// OUT may be absent, an empty directory or an earlier pretrain-bev output
// (replaced at the end); anything else is refused before any work.
void check_out_dir(const std::string& out) {
  std::error_code ec;
  const fs::path p(out);
  if (!fs::exists(p, ec)) {
    const fs::path parent = fs::absolute(p).parent_path();
    if (!fs::is_directory(parent, ec)) throw_bad_input("--out " + out + ": parent directory " + parent.string() + " does not exist");
    return;
  }
  if (!fs::is_directory(p, ec)) throw_bad_input("--out " + out + ": exists and is not a directory");
  if (fs::is_empty(p, ec)) return;
  if (fs::exists(p / "metrics.json") && fs::exists(p / "encoder.safetensors")) return;
  throw_bad_input("--out " + out + ": exists and is not a pretrain-bev output (remove it or choose another)");
}

// 5 % linear warm-up, then cosine decay from the peak to 5 % of it.
double lr_at(int64_t step, int64_t steps, double peak) {
  const double warm = std::max(1.0, 0.05 * static_cast<double>(steps));
  const double s = static_cast<double>(step);
  if (s < warm) return peak * (s + 1) / warm;
  const double u = (s - warm) / std::max(1.0, static_cast<double>(steps) - warm);
  return peak * (0.05 + 0.95 * 0.5 * (1 + std::cos(M_PI * std::min(1.0, u))));
}

std::vector<std::vector<BevSampleKey>> batches_of(const std::vector<BevSampleKey>& keys, int64_t batch) {
  std::vector<std::vector<BevSampleKey>> out;
  for (size_t i = 0; i < keys.size(); i += static_cast<size_t>(batch))
    out.emplace_back(keys.begin() + static_cast<std::ptrdiff_t>(i),
                     keys.begin() + static_cast<std::ptrdiff_t>(std::min(keys.size(), i + static_cast<size_t>(batch))));
  return out;
}

// `count` full batches: balanced draws over the task groups, or consecutive
// shuffled epochs of the training split.
std::vector<std::vector<BevSampleKey>> training_plan(const BevPretrainData& data, uint64_t seed, int64_t count,
                                                     int64_t batch, bool balanced) {
  if (balanced) return batches_of(data.balanced_draw(seed, count * batch), batch);
  std::vector<std::vector<BevSampleKey>> plan;
  std::vector<BevSampleKey> pool;
  for (int64_t epoch = 0; static_cast<int64_t>(plan.size()) < count; ++epoch) {
    auto order = data.epoch_order(seed, epoch);
    pool.insert(pool.end(), order.begin(), order.end());
    while (static_cast<int64_t>(pool.size()) >= batch && static_cast<int64_t>(plan.size()) < count) {
      plan.emplace_back(pool.begin(), pool.begin() + batch);
      pool.erase(pool.begin(), pool.begin() + batch);
    }
  }
  return plan;
}

std::vector<std::string> val_recordings(const data::Dataset& d) {
  std::vector<std::string> out;
  for (size_t i = 0; i < d.sequences().size(); ++i)
    if (d.split_of(static_cast<int>(i)) == data::Split::Val) out.push_back(d.sequences()[i].name);
  return out;
}

nlohmann::json nullable(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

// "mean_iou" averages the classes that occur (in labels or prediction).
nlohmann::json metrics_json(const BevMetrics& m) {
  nlohmann::json iou = nlohmann::json::object(), cells = nlohmann::json::object();
  double sum = 0;
  int n = 0;
  for (int c = 1; c <= data::kBevLabelClasses; ++c) {
    iou[data::bev_label_class_name(c)] = nullable(m.iou(c));
    cells[data::bev_label_class_name(c)] = {{"labels", m.label_cells(c)}, {"predicted", m.predicted_cells(c)}};
    if (std::isfinite(m.iou(c))) sum += m.iou(c), ++n;
  }
  return {{"occupancy_iou", nullable(m.occupancy_iou())},
          {"iou", iou},
          {"mean_iou", n ? nlohmann::json(sum / n) : nlohmann::json(nullptr)},
          {"height_mae_m", nullable(m.height_mae())},
          {"cells", m.cells()},
          {"occupied_fraction", m.cells() > 0 ? m.occupied_cells() / m.cells() : 0.0},
          {"class_cells", cells}};
}

struct Evaluation {
  BevMetrics all{data::kBevLabelClasses};
  std::map<std::string, BevMetrics> by_group;  // task group ("unknown" when not known)
};

Evaluation evaluate(BevPretrainer& trainer, const BevPretrainData& data, const std::vector<BevSampleKey>& keys,
                    int64_t batch, int workers) {
  Evaluation e;
  const auto plan = batches_of(keys, batch);
  BevBatchStream stream(data, plan, workers);
  for (const auto& keys_of_batch : plan) {
    auto b = stream.next();
    const BevPrediction p = trainer.predict(b->points, b->batch_index, b->batch_size);
    e.all.add(p, b->labels);
    for (int64_t i = 0; i < b->batch_size; ++i) {
      const std::string& g = data.dataset().sequences()[keys_of_batch[i].sequence].task_group;
      auto it = e.by_group.try_emplace(g.empty() ? "unknown" : g, data::kBevLabelClasses).first;
      auto one = [i](const torch::Tensor& t) { return t.defined() ? t.slice(0, i, i + 1) : t; };
      it->second.add({one(p.occupancy), one(p.cls), one(p.height)},
                     {one(b->labels.occupancy), one(b->labels.cls), one(b->labels.height), one(b->labels.valid)});
    }
  }
  return e;
}

struct LossRecord {
  double total, occupancy, cls, height;
};

// Loss history summarised: first/last means and at most 50 window means.
nlohmann::json loss_json(const std::vector<LossRecord>& losses) {
  auto mean = [&](size_t from, size_t to, auto field) {
    double s = 0;
    for (size_t i = from; i < to; ++i) s += field(losses[i]);
    return s / static_cast<double>(std::max<size_t>(1, to - from));
  };
  auto total = [](const LossRecord& l) { return l.total; };
  const size_t n = losses.size(), head = std::min<size_t>(10, n), tail = std::max<size_t>(1, n / 10);
  nlohmann::json curve = nlohmann::json::array();
  const size_t window = std::max<size_t>(1, (n + 49) / 50);
  for (size_t from = 0; from < n; from += window) {
    const size_t to = std::min(n, from + window);
    curve.push_back({{"step", to},
                     {"total", mean(from, to, total)},
                     {"occupancy", mean(from, to, [](const LossRecord& l) { return l.occupancy; })},
                     {"cls", mean(from, to, [](const LossRecord& l) { return l.cls; })},
                     {"height", mean(from, to, [](const LossRecord& l) { return l.height; })}});
  }
  return {{"first", mean(0, head, total)}, {"last", mean(n - tail, n, total)}, {"curve", curve}};
}

// OUT replaced as a whole once complete (replace_dir_atomic).
void write_outputs(BevPretrainer& trainer, const Config& config, const nlohmann::json& summary, const std::string& out) {
  replace_dir_atomic(out, [&](const std::string& staging_dir) {
    const fs::path staging(staging_dir);
    save_encoder(*trainer.encoder, config, staging.string());
    std::vector<NamedTensor> head;
    for (const auto& p : trainer.head->named_parameters()) head.push_back({p.key(), p.value().detach().contiguous()});
    for (const auto& b : trainer.head->named_buffers()) head.push_back({b.key(), b.value().detach().contiguous()});
    save_safetensors((staging / "bev_head.safetensors").string(), head,
                     {{"format", "sensvla-bev-head"}, {"classes", "background,pile,wall,dump_target,rock"}});
    write_file_atomic((staging / "metrics.json").string(), summary.dump(2) + "\n");
  });
}

// OUT.checkpoint beside OUT: state.safetensors (BevPretrainer::state) and
// state.json {"step", "run", "losses", "val_curve"}, replaced as a whole.
fs::path checkpoint_dir(const std::string& out) {
  const fs::path target = fs::absolute(out).lexically_normal();
  return target.parent_path() / (target.filename().string() + ".checkpoint");
}

// What must match for a checkpoint to be continued.
nlohmann::json run_identity(const PretrainBevOptions& options, size_t train_samples) {
  return {{"steps", options.steps},
          {"batch", options.batch},
          {"lr", options.lr},
          {"seed", options.seed},
          {"balance_task_groups", options.balance_task_groups},
          {"head_hidden", options.head_hidden},
          {"max_label_age_s", options.max_label_age_s},
          {"lidar", nlohmann::json::parse(config_to_json(options.config))["lidar"]},
          {"train_samples", train_samples}};
}

void save_checkpoint(const BevPretrainer& trainer, const fs::path& dir, int64_t step, const nlohmann::json& run,
                     const std::vector<LossRecord>& losses, const nlohmann::json& val_curve) {
  replace_dir_atomic(dir.string(), [&](const std::string& staging_dir) {
    const fs::path staging(staging_dir);
    std::vector<NamedTensor> tensors;
    for (auto& [k, v] : trainer.state()) tensors.push_back({k, v.contiguous()});
    save_safetensors((staging / "state.safetensors").string(), tensors, {{"step", std::to_string(step)}});
    nlohmann::json l = nlohmann::json::array();
    for (const auto& r : losses) l.push_back({r.total, r.occupancy, r.cls, r.height});
    nlohmann::json doc = {{"step", step}, {"run", run}, {"losses", l}, {"val_curve", val_curve}};
    write_file_atomic((staging / "state.json").string(), doc.dump() + "\n");
  });
}

// -> the step to continue from; fills losses and val_curve.
int64_t load_checkpoint(BevPretrainer& trainer, const fs::path& dir, const nlohmann::json& run,
                        std::vector<LossRecord>* losses, nlohmann::json* val_curve) {
  recover_replaced_dir(dir.string());  // a run killed between the two renames of save_checkpoint
  const std::string json_path = (dir / "state.json").string();
  if (!fs::exists(json_path)) throw_bad_input(dir.string() + ": no pretrain-bev checkpoint to resume from");
  auto doc = nlohmann::json::parse(read_file(json_path), nullptr, false);
  if (doc.is_discarded() || !doc.contains("step") || !doc.contains("run"))
    throw_bad_input(json_path + ": not a pretrain-bev checkpoint (expected keys step, run, losses, val_curve)");
  // Only the keys this run checks: a checkpoint may carry more.
  nlohmann::json saved = nlohmann::json::object();
  for (const auto& [k, v] : run.items())
    if (doc["run"].contains(k)) saved[k] = doc["run"][k];
  const std::string diff = json_difference(saved, run, "the checkpoint", "this run");
  if (!diff.empty())
    throw_bad_input(json_path + ": " + diff + " (resume with the same options, or start without --resume)");
  const std::string st_path = (dir / "state.safetensors").string();
  auto file = SafetensorsFile::open(st_path);
  std::map<std::string, torch::Tensor> tensors;
  for (const auto& n : file->names()) tensors[n] = file->tensor(n).clone();
  const int64_t step = doc["step"].get<int64_t>();
  auto meta = file->metadata();
  if (meta.count("step") == 0 || meta.at("step") != std::to_string(step))
    throw_bad_input(st_path + ": holds step " + (meta.count("step") ? meta.at("step") : "?") + ", state.json step " +
                    std::to_string(step));
  trainer.load_state(tensors, st_path);
  losses->clear();
  for (const auto& r : doc["losses"]) losses->push_back({r[0].get<double>(), r[1].get<double>(), r[2].get<double>(), r[3].get<double>()});
  *val_curve = doc["val_curve"];
  return step;
}

}  // namespace

nlohmann::json pretrain_bev(const PretrainBevOptions& options) {
  Stopwatch total;
  check_options(options);
  check_out_dir(options.out_dir);
  const BevShape shape = bev_shape(options.config.lidar);  // BadInput for an unusable grid
  if (options.threads > 0) at::set_num_threads(options.threads);

  data::DatasetOptions dataset_options;
  dataset_options.dir = options.data_dir;
  dataset_options.config = options.config.data;
  dataset_options.split_file = options.split_file;
  dataset_options.quiet = options.quiet;
  data::Dataset dataset(dataset_options);
  BevPretrainData data(dataset, options.config.lidar, options.max_label_age_s);
  const auto& train = data.samples(data::Split::Train);
  const auto val = data.spread(data::Split::Val, options.val_samples);
  if (train.empty())
    throw_bad_input(options.data_dir +
                    ": no labelled training sample (every training recording lacks kept ticks with a ground-truth BEV map)");
  if (val.empty()) {
    throw_bad_input(options.data_dir + ": no labelled validation sample (" + std::to_string(dataset.sequences().size()) +
                    " recordings, data.val_fraction " + std::to_string(options.config.data.val_fraction) +
                    "; add recordings or pass --split)");
  }
  const double index_seconds = total.seconds();

  torch::manual_seed(options.seed);
  BevPretrainer trainer(options.config.lidar, data::kBevLabelClasses, options.lr, options.head_hidden);
  std::vector<LossRecord> losses;
  nlohmann::json val_curve = nlohmann::json::array();
  const fs::path ckpt = checkpoint_dir(options.out_dir);
  const nlohmann::json identity = run_identity(options, train.size());
  int64_t first_step = 0;
  if (options.resume) {
    first_step = load_checkpoint(trainer, ckpt, identity, &losses, &val_curve);
    SENSVLA_LOG(Info) << "pretrain-bev: resuming " << ckpt.string() << " at step " << first_step;
  } else if (fs::exists(ckpt)) {
    SENSVLA_LOG(Info) << "pretrain-bev: starting afresh, removing " << ckpt.string() << " (pass --resume to continue it)";
    fs::remove_all(ckpt);
  }
  auto plan = training_plan(data, options.seed, options.steps, options.batch, options.balance_task_groups);
  plan.erase(plan.begin(), plan.begin() + std::min<int64_t>(first_step, static_cast<int64_t>(plan.size())));
  BevBatchStream stream(data, std::move(plan), options.workers);
  ProgressOptions po;
  po.unit = "step";
  po.quiet = options.quiet;
  Stopwatch train_watch;
  double val_seconds = 0, wait_seconds = 0;
  {
    Progress progress("pretrain-bev", options.steps, po);
    progress.set(first_step);
    for (int64_t step = first_step; step < options.steps; ++step) {
      Stopwatch wait;
      auto batch = stream.next();
      wait_seconds += wait.seconds();
      torch::manual_seed(options.seed * 1000003ull + static_cast<uint64_t>(step));  // any draw of a step repeats on resume
      if (step == 0 && batch->labels.valid.any().item<bool>()) {
        auto& l = batch->labels;
        trainer.init_height_bias(l.height.masked_select(l.valid).mean().item<double>());
      }
      trainer.set_lr(lr_at(step, options.steps, options.lr));
      const BevLoss loss = trainer.step(batch->points, batch->batch_index, batch->batch_size, batch->labels);
      losses.push_back({loss.total.item<double>(), loss.occupancy, loss.cls, loss.height});
      char postfix[96];
      std::snprintf(postfix, sizeof postfix, "loss %.3f", losses.back().total);
      progress.set_postfix(postfix);
      progress.advance();
      if (options.val_every > 0 && (step + 1) % options.val_every == 0 && step + 1 < options.steps) {
        Stopwatch w;
        auto m = metrics_json(evaluate(trainer, data, val, options.batch, options.workers).all);
        val_curve.push_back({{"step", step + 1}, {"occupancy_iou", m["occupancy_iou"]}, {"mean_iou", m["mean_iou"]}});
        val_seconds += w.seconds();
      }
      if (options.checkpoint_every > 0 && (step + 1) % options.checkpoint_every == 0 && step + 1 < options.steps)
        save_checkpoint(trainer, ckpt, step + 1, identity, losses, val_curve);
    }
    progress.finish();
  }
  const double train_seconds = train_watch.seconds() - val_seconds;
  const double build_seconds = stream.build_seconds();

  Stopwatch bn_watch;
  {
    BevBatchStream bn(data,
                      training_plan(data, options.seed ^ 0x6e6f726dull, options.bn_batches, options.batch,
                                    options.balance_task_groups),
                      options.workers);
    trainer.recalibrate_batchnorm([&](torch::Tensor& points, torch::Tensor& index, int64_t& size) {
      auto b = bn.next();
      if (!b) return false;
      points = b->points, index = b->batch_index, size = b->batch_size;
      return true;
    });
  }
  const double bn_seconds = bn_watch.seconds();
  Stopwatch val_watch;
  const Evaluation evaluation = evaluate(trainer, data, val, options.batch, options.workers);
  val_seconds += val_watch.seconds();

  nlohmann::json summary = {
      {"steps", options.steps},
      {"batch", options.batch},
      {"lr", options.lr},
      {"seed", options.seed},
      {"balance_task_groups", options.balance_task_groups},
      {"config", options.config.name},
      {"bev_shape", {shape.channels, shape.height, shape.width}},
      {"label_cell_m", data.grid().cell},
      {"samples",
       {{"train", train.size()},
        {"val", data.samples(data::Split::Val).size()},
        {"val_evaluated", val.size()},
        {"unlabelled", {{"train", data.unlabelled(data::Split::Train)}, {"val", data.unlabelled(data::Split::Val)}}},
        {"recordings_without_ground_truth", data.without_ground_truth()},
        {"val_recordings", val_recordings(dataset)}}},
      {"loss", loss_json(losses)},
      {"val", metrics_json(evaluation.all)},
      {"val_curve", val_curve},
      {"samples_per_s", static_cast<double>((options.steps - first_step) * options.batch) / std::max(1e-9, train_seconds)},
      {"resumed_at_step", first_step},
      {"threads", at::get_num_threads()},
      {"workers", options.workers},
      {"out", options.out_dir},
      {"encoder_weights_hash", encoder_weights_hash(*trainer.encoder)}};
  // "total" is up to writing OUT (a few milliseconds for tiny).
  // "train_data_wait": of "train", the time the trainer waited for a batch;
  // "train_batch_build": worker time spent building the training batches.
  summary["seconds"] = {{"index", index_seconds},       {"train", train_seconds},
                        {"train_data_wait", wait_seconds}, {"train_batch_build", build_seconds},
                        {"bn", bn_seconds},             {"validation", val_seconds},
                        {"total", total.seconds()}};
  nlohmann::json groups = nlohmann::json::object();
  for (const auto& [g, m] : evaluation.by_group) groups[g] = metrics_json(m);
  summary["val"]["by_task_group"] = groups;
  write_outputs(trainer, options.config, summary, options.out_dir);
  std::error_code ec;
  fs::remove_all(ckpt, ec);
  return summary;
}

}  // namespace sensvla::lidar

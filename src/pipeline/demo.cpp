// The demo pipeline (see demo.h). Each stage is one function that calls
// the same library entry point as its own command and records what it
// produced in demo.json; run_demo times them in order and the report
// module renders report.md from the document.
#include "pipeline/demo.h"

#include <torch/version.h>

#include <algorithm>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/build_paths.h"
#include "core/config.h"
#include "core/error.h"
#include "core/format.h"
#include "core/progress.h"
#include "core/timer.h"
#include "closed_loop/drive.h"
#include "closed_loop/report.h"
#include "data/dataset.h"
#include "eval/bootstrap.h"
#include "eval/evaluator.h"
#include "eval/metrics.h"
#include "eval/qualitative.h"
#include "eval/report.h"
#include "eval/seeds.h"
#include "lidar/bev_pretrain_run.h"
#include "sim/simulator.h"
#include "train/trainer.h"
#include "vlm/random_checkpoint.h"
#include "vlm/vision_pretrain.h"

namespace sensvla::pipeline {
namespace fs = std::filesystem;

DemoScale demo_scale(const std::string& name) {
  DemoScale s;
  s.name = name;
  if (name == "quick") {
    s.loading_sequences = s.driving_sequences = 5;
    s.val_per_group = 1;
    s.test_per_group = 1;
    s.duration_s = 30;
    s.bev_steps = 300;
    s.train_steps = 0;  // the config's 3 epochs of the 6 training sequences; the encoder cache makes 2 and 3 cheap
                        // (LoRA frozen for the first 1/30 of them, train.lora_freeze_share)
    s.val_every = 160;
    s.val_batches = 8;
    s.viz_every = 4;
    s.eval_stride = 5;
    s.vision_steps = 200;
    s.drive_episodes = 2;
    s.drive_duration_s = 40;
  } else if (name == "full") {
    s.loading_sequences = s.driving_sequences = 20;
    s.val_per_group = 3;
    s.test_per_group = 5;  // 10 test sequences: what the intervals resample
    s.duration_s = 60;
    s.bev_steps = 1500;
    // ~1 epoch of the 24 training sequences (~32k samples): more sequences, not more passes over few, is what
    // held-out sequences need (docs/eval.md). LoRA is frozen for steps 1-133 and trains in the other 3,867.
    s.train_steps = 4000;
    s.val_every = 1000;
    s.val_batches = 64;
    s.viz_every = 2;
    s.eval_stride = 4;
    s.vision_steps = 800;
    s.drive_episodes = 5;
    s.drive_duration_s = 60;
    s.training_seeds = 3;
  } else if (name == "smoke") {  // the pipeline's own test: every stage, minutes not tens of minutes
    s.loading_sequences = s.driving_sequences = 3;
    s.val_per_group = 1;
    s.test_per_group = 1;
    s.duration_s = 12;
    s.bev_steps = 20;
    s.train_steps = 12;
    s.val_every = 6;
    s.val_batches = 2;
    s.viz_every = 4;
    s.eval_stride = 2;
    s.vision_steps = 6;
    s.drive_episodes = 1;
    s.drive_duration_s = 8;
    s.training_seeds = 2;  // the seed loop and its summary run too
  } else {
    throw_bad_input("--scale: \"" + name + "\", expected quick, full or smoke");
  }
  return s;
}

namespace {

constexpr const char* kMarker = ".sensvla-demo";
constexpr const char* kModels[] = {"baseline", "sensvla"};

// A path given relative to the working directory if it is there, else to the sources.
std::string source_file(const std::string& relative) {
  if (fs::exists(relative)) return fs::absolute(relative).string();
  return build_paths::source_path(relative);
}

std::string first_line_of(const std::string& path, const std::string& key) {
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);) {
    if (line.rfind(key, 0) == 0) {
      auto colon = line.find(':');
      std::string v = colon == std::string::npos ? line : line.substr(colon + 1);
      v.erase(0, v.find_first_not_of(" \t"));
      return v;
    }
  }
  return "";
}

nlohmann::json machine_json() {
  const std::string cpu = first_line_of("/proc/cpuinfo", "model name");
  const std::string mem = first_line_of("/proc/meminfo", "MemTotal");
  double gib = 0;
  if (!mem.empty()) gib = std::stod(mem) / (1024.0 * 1024.0);
  std::ostringstream os;
  os << std::thread::hardware_concurrency() << " cores" << (cpu.empty() ? "" : " (" + cpu + ")") << ", "
     << static_cast<int>(gib + 0.5) << " GiB, LibTorch " << TORCH_VERSION << " CPU";
  return {{"cores", std::thread::hardware_concurrency()},
          {"cpu", cpu},
          {"memory_gib", gib},
          {"libtorch", TORCH_VERSION},
          {"description", os.str()}};
}

std::string today() {
  std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d", std::gmtime(&t));
  return buf;
}

nlohmann::json scale_json(const DemoScale& s) {
  return {{"loading_sequences", s.loading_sequences}, {"driving_sequences", s.driving_sequences},
          {"val_per_group", s.val_per_group},         {"test_per_group", s.test_per_group},
          {"duration_s", s.duration_s},
          {"bev_steps", s.bev_steps},                 {"train_steps", s.train_steps},
          {"val_every", s.val_every},                 {"val_batches", s.val_batches},
          {"viz_every", s.viz_every},                 {"eval_stride", s.eval_stride},
          {"vision_steps", s.vision_steps},
          {"drive_episodes", s.drive_episodes},       {"drive_duration_s", s.drive_duration_s},
          {"training_seeds", s.training_seeds}};
}

// Prepares OUT: refuses a non-empty directory that is not a demo's, empties a previous demo.
void prepare_out(const fs::path& out) {
  if (fs::exists(out)) {
    if (!fs::is_directory(out)) throw_bad_input(out.string() + ": exists and is not a directory");
    if (!fs::is_empty(out) && !fs::exists(out / kMarker)) {
      throw_bad_input(out.string() + ": not empty and not a previous demo directory (no " + kMarker +
                      "); choose another --out");
    }
    fs::remove_all(out);
  }
  fs::create_directories(out);
  write_file_atomic((out / kMarker).string(), "sensvla demo output; `sensvla demo` replaces this directory\n");
}

// What the stages share: the options, where each output goes, and demo.json
// as the stages fill it in.
struct DemoRun {
  DemoOptions options;
  DemoScale scale;
  Config config;
  fs::path out;
  std::string tokenizer;
  std::string data_dir, split_file, vlm_dir, bev_dir;
  int jobs = 1;
  nlohmann::json doc;

  // The training seeds, the first being options.seed: its runs keep the
  // top-level train/ and eval/ directories.
  std::vector<uint64_t> seeds() const {
    std::vector<uint64_t> list;
    for (int k = 0; k < std::max(1, scale.training_seeds); ++k) list.push_back(options.seed + static_cast<uint64_t>(k));
    return list;
  }
  fs::path seed_root(uint64_t seed) const { return seed == options.seed ? out : out / "seeds" / std::to_string(seed); }
  std::string train_dir(const std::string& model, uint64_t seed) const {
    return (seed_root(seed) / "train" / model).string();
  }
  std::string train_dir(const std::string& model) const { return train_dir(model, options.seed); }
  std::string eval_dir(const std::string& model, uint64_t seed) const {
    return (seed_root(seed) / "eval" / model).string();
  }
};

// Runs the stages in order with a line on stderr before and after each,
// and keeps the time each took.
class StageRunner {
 public:
  explicit StageRunner(int total_stages) : total_(total_stages) {}

  template <typename F>
  void run(const std::string& name, const std::string& what, F&& stage) {
    ++index_;
    std::fprintf(stderr, "[demo %d/%d] %s: %s\n", index_, total_, name.c_str(), what.c_str());
    std::fflush(stderr);
    Stopwatch watch;
    stage();
    const double seconds = watch.seconds();
    times_.add(name, seconds);
    std::fprintf(stderr, "[demo %d/%d] %s done in %s (total %s)\n", index_, total_, name.c_str(),
                 format_duration(seconds).c_str(), format_duration(all_.seconds()).c_str());
    std::fflush(stderr);
  }

  // [{"name", "seconds"}] of the stages run so far.
  nlohmann::json stages_json() const {
    nlohmann::json list = nlohmann::json::array();
    for (const auto& [name, stat] : times_.stages()) list.push_back({{"name", name}, {"seconds", stat.total}});
    return list;
  }
  double seconds() const { return all_.seconds(); }

 private:
  int total_;
  int index_ = 0;
  Stopwatch all_;
  StageTimes times_;
};

// 1: loading and driving sequences, each group from its own seed.
void simulate(DemoRun& run) {
  nlohmann::json files = nlohmann::json::array();
  for (const char* scenario : {"loading", "driving"}) {
    const bool loading = std::string(scenario) == "loading";
    sim::SimOptions so;
    so.scenario = scenario;
    so.duration_s = run.scale.duration_s;
    so.seed = run.options.seed * 2 + (loading ? 0 : 1);
    so.camera_labels = run.scale.vision_steps > 0;  // the vision tower's pretraining targets
    sim::validate(so);
    const int sequences = loading ? run.scale.loading_sequences : run.scale.driving_sequences;
    ProgressOptions po;
    po.unit = "sim-s";
    po.quiet = run.options.quiet;
    Progress bar(std::string("simulate ") + scenario, static_cast<int64_t>(sequences * run.scale.duration_s), po);
    auto results = sim::simulate_dataset(so, run.data_dir, sequences, run.jobs,
                                         [&](double s) { bar.advance(static_cast<int64_t>(s)); });
    bar.finish();
    for (const auto& r : results) {
      files.push_back({{"path", fs::path(r.path).filename().string()}, {"scenario", r.scenario},
                       {"bytes", r.bytes}, {"outage", r.outage},
                       {"missing_calibration", r.missing_calibration}, {"collision", r.collision}});
    }
  }
  run.doc["simulation"] = {{"preset", "demo"}, {"duration_s", run.scale.duration_s}, {"files", files}};
}

// 2: index; hold out the last test_per_group sequences of each group (the
// scenario each was simulated as) for test and the val_per_group before them
// for validation, so that both have both groups.
void index_dataset(DemoRun& run) {
  std::vector<data::GroupedSequence> sequences;
  for (const auto& f : run.doc["simulation"]["files"])
    sequences.push_back({fs::path(f["path"].get<std::string>()).stem().string(), f["scenario"].get<std::string>()});
  data::write_split_file(run.split_file, data::hold_out_last_per_group(sequences, run.scale.val_per_group,
                                                                              run.scale.test_per_group));
  data::DatasetOptions dopt;
  dopt.dir = run.data_dir;
  dopt.config = run.config.data;
  dopt.split_file = run.split_file;
  dopt.quiet = run.options.quiet;
  data::Dataset dataset(dopt);
  run.doc["data"] = dataset.report();
  write_file_atomic((run.out / "index.json").string(), run.doc["data"].dump(2) + "\n");
}

// 3: the frozen VLM base (random: no Qwen3-VL weights are reachable here).
void make_vlm(DemoRun& run) {
  vlm::RandomCheckpointOptions ro;
  ro.seed = run.options.seed;
  ro.tokenizer_json = run.tokenizer;
  auto info = vlm::write_random_checkpoint(run.vlm_dir, vlm::tiny_qwen3vl_config(run.config.vlm.n_layers), ro);
  run.doc["vlm"] = {{"dir", run.vlm_dir}, {"parameters", info.parameters}, {"random", true}};
  run.config.vlm.checkpoint = run.vlm_dir;
}

// 3b: the vision tower pretrained on the simulator's camera labels (class
// and depth per pixel), standing in for web-scale pretraining; both models
// then freeze it as the paper freezes Qwen3-VL's.
void pretrain_vision(DemoRun& run) {
  vlm::PretrainVisionOptions vo;
  vo.data_dir = run.data_dir;
  vo.vlm_dir = run.vlm_dir;
  vo.out_dir = (run.out / "vlm_vision").string();
  vo.split_file = run.split_file;
  vo.steps = run.scale.vision_steps;
  vo.seed = run.options.seed;
  vo.quiet = run.options.quiet;
  run.doc["vision"] = vlm::pretrain_vision(vo);
  run.vlm_dir = vo.out_dir;
  run.config.vlm.checkpoint = run.vlm_dir;
}

// 4: BEV encoder pretraining on the simulator's ground-truth maps.
void pretrain_bev(DemoRun& run) {
  lidar::PretrainBevOptions po;
  po.config = run.config;
  po.data_dir = run.data_dir;
  po.out_dir = run.bev_dir;
  po.split_file = run.split_file;
  po.steps = run.scale.bev_steps;
  po.seed = run.options.seed;
  po.quiet = run.options.quiet;
  run.doc["bev"] = lidar::pretrain_bev(po);
}

// 5, 6: one of the two policies with one training seed; both get the same
// data and schedule, and every run reads and fills one cache of frozen
// encoder outputs (its entries are keyed by the encoders' weights, so the
// baseline's vision entries serve sensVLA and every seed).
nlohmann::json train_model(DemoRun& run, const std::string& model, uint64_t seed) {
  train::TrainOptions to;
  to.config = run.config;
  to.config.train.seed = static_cast<int64_t>(seed);
  to.data_dir = run.data_dir;
  to.split_file = run.split_file;
  to.run_dir = run.train_dir(model, seed);
  to.cache_dir = (run.out / "cache").string();
  to.model = model;
  to.vlm_dir = run.vlm_dir;
  if (model == "sensvla") to.bev_encoder_dir = run.bev_dir;
  to.max_steps = run.scale.train_steps;
  to.val_every = run.scale.val_every;
  to.val_batches = run.scale.val_batches;
  to.quiet = run.options.quiet;
  return train::train(to);
}

void train_seeds(DemoRun& run, const std::string& model) {
  for (uint64_t seed : run.seeds()) {
    nlohmann::json summary = train_model(run, model, seed);
    if (seed == run.options.seed) {
      run.doc["train"][model] = summary;
    } else {
      run.doc["seeds"]["train"][std::to_string(seed)][model] = {
          {"dir", run.train_dir(model, seed)},          {"steps", summary["steps"]},
          {"final_loss", summary["final_loss"]},        {"best_val_agg_z", summary["best_val_agg_z"]},
          {"samples_per_s", summary["samples_per_s"]}, {"seconds", summary["seconds"]},
          {"lora", summary["lora"]}};
    }
  }
}

// The paper's findings on the test split, each decided by its 95 % interval
// from resampling the test sequences (eval/bootstrap.h) for the mean of the
// models trained with every seed; the same resamples give the report's
// intervals. base[k] and ours[k] are seed k's runs.
nlohmann::json check_findings(const std::vector<eval::ModelMetrics>& base, const std::vector<eval::ModelMetrics>& ours) {
  std::vector<eval::ModelMetrics> models(base);
  models.insert(models.end(), ours.begin(), ours.end());
  std::vector<size_t> b, o;
  for (size_t k = 0; k < base.size(); ++k) b.push_back(k);
  for (size_t k = 0; k < ours.size(); ++k) o.push_back(base.size() + k);
  const eval::SequenceBootstrap boot(models);
  return eval::paper_findings(models, boot, b, o);
}

// 7: evaluation of the best checkpoint of every run (EMA weights, chosen on
// validation) on the test split, every ablation, with the same noise seed
// for all; then the paper's findings checked on the seeds' mean, and the
// spread across seeds.
void evaluate_models(DemoRun& run) {
  const std::vector<uint64_t> seeds = run.seeds();
  std::map<std::string, std::vector<nlohmann::json>> metrics;
  for (uint64_t seed : seeds) {
    for (const char* model : kModels) {
      const fs::path train_dir = run.train_dir(model, seed);
      eval::EvalOptions eo;
      eo.checkpoint_dir = (train_dir / "best").string();
      if (!fs::exists(eo.checkpoint_dir)) eo.checkpoint_dir = (train_dir / "last").string();
      eo.data_dir = run.data_dir;
      eo.split_file = run.split_file;
      eo.out_dir = run.eval_dir(model, seed);
      eo.seed = static_cast<int64_t>(run.options.seed);
      eo.save_predictions = seed == run.options.seed;  // the pictures read the first seed's
      eo.stride = run.scale.eval_stride;
      eo.quiet = run.options.quiet;
      metrics[model].push_back(eval::evaluate(eo));
    }
  }
  for (const char* model : kModels) run.doc["eval"][model] = metrics[model][0];
  // Each run's metrics, named by its file under OUT.
  auto runs = [&](const char* model, const char* name) {
    std::vector<eval::ModelMetrics> list;
    for (size_t k = 0; k < seeds.size(); ++k)
      list.push_back({name, fs::path(run.eval_dir(model, seeds[k])).lexically_relative(run.out).string() + "/metrics.json",
                      &metrics[model][k]});
    return list;
  };
  const std::vector<eval::ModelMetrics> base = runs("baseline", "baseline"), ours = runs("sensvla", "sensVLA");
  run.doc["findings"] = check_findings(base, ours);
  if (seeds.size() > 1) {
    run.doc["seeds"]["first_seed_findings"] = check_findings({base[0]}, {ours[0]});
    run.doc["seeds"]["summary"] = eval::seed_summary(base, ours, seeds);
  }
}

// 8: for each model, the middle kept tick of the first test sequence
// of each group; sensVLA's per-sequence trace of that sequence too.
void draw_pictures(DemoRun& run) {
  nlohmann::json pictures = nlohmann::json::array();
  fs::create_directories(run.out / "pictures");
  for (const std::string model : {"sensvla", "baseline"}) {
    eval::VizOptions vo;
    vo.checkpoint_dir = run.doc["eval"][model]["checkpoint"].get<std::string>();
    vo.data_dir = run.data_dir;
    vo.split_file = run.split_file;
    eval::VizSession session(vo);
    const auto& ds = session.dataset();
    for (const std::string group : {"loading", "driving"}) {
      for (int s = 0; s < static_cast<int>(ds.sequences().size()); ++s) {
        const auto& seq = ds.sequences()[s];
        if (seq.task_group != group || ds.split_of(s) != data::Split::Test || seq.kept.empty()) continue;
        const int64_t t0 = seq.kept[seq.kept.size() / 2];
        const std::string png = "pictures/" + model + "_" + group + ".png";
        auto info = eval::render_sample_png(session, session.find_sample(eval::sample_id(seq.name, t0)),
                                            (run.out / png).string());
        pictures.push_back({{"file", png}, {"model", model}, {"kind", "sample"}, {"group", group},
                            {"sample", info["sample"]}, {"fde_m", info["fde_m"]}});
        if (model == "sensvla") {
          const std::string trace = "pictures/sensvla_trace_" + group + ".png";
          eval::render_sequence_png(session, s, (run.out / trace).string(), 0, static_cast<int>(run.scale.viz_every));
          pictures.push_back({{"file", trace}, {"model", model}, {"kind", "sequence"}, {"group", group},
                              {"sequence", seq.name}});
        }
        break;
      }
    }
  }
  run.doc["pictures"] = pictures;
}


// 9: the closed loop (`sensvla drive`): each model drives a few loading and
// driving episodes in the simulator, with every sensor and with a camera
// blackout from halfway; the test seeds are beyond the training sequences'.
void drive_models(DemoRun& run) {
  nlohmann::json runs = nlohmann::json::array();
  const double half = run.scale.drive_duration_s / 2;
  const std::string blackout = "cameras:black@" + format_fixed(half, 0);
  for (const char* model : kModels) {
    const std::string checkpoint = run.doc["eval"][model]["checkpoint"].get<std::string>();
    for (const char* scenario : {"loading", "driving"}) {
      for (const std::string& faults : {std::string(), blackout}) {
        loop::DriveOptions o;
        o.policy = checkpoint;
        o.scenario = scenario;
        o.episodes = run.scale.drive_episodes;
        o.duration_s = run.scale.drive_duration_s;
        o.seed = 1000 + run.options.seed;
        o.faults = faults;
        o.record = false;  // the pictures and tables, not an MCAP per episode
        const std::string name = std::string(model) + "_" + scenario + (faults.empty() ? "" : "_camera_blackout");
        o.out_dir = (run.out / "closed_loop" / name).string();
        ProgressOptions po;
        po.unit = "sim-s";
        po.quiet = run.options.quiet;
        Progress bar("drive " + name, static_cast<int64_t>(o.episodes * o.duration_s), po);
        const loop::DriveResult r = loop::drive(o, [&](double sec) { bar.advance(static_cast<int64_t>(sec + 0.5)); });
        bar.finish();
        loop::write_drive_outputs(r, o.out_dir);
        runs.push_back({{"model", model}, {"scenario", scenario}, {"faults", faults.empty() ? "none" : faults},
                        {"summary", loop::summary_json(r.episodes)}, {"report", "closed_loop/" + name + "/report.md"}});
      }
    }
  }
  run.doc["closed_loop"] = {{"episodes", run.scale.drive_episodes}, {"duration_s", run.scale.drive_duration_s},
                            {"executor", "receding"}, {"latency", "fixed:120"}, {"runs", runs}};
}

}  // namespace

nlohmann::json run_demo(const DemoOptions& options) {
  DemoRun run;
  run.options = options;
  run.scale = demo_scale(options.scale);
  run.out = fs::absolute(options.out_dir).lexically_normal();
  const std::string config_path = options.config.empty() ? source_file("configs/tiny.toml") : options.config;
  run.tokenizer = options.tokenizer.empty() ? build_paths::qwen3_tokenizer_json() : options.tokenizer;
  if (!fs::exists(run.tokenizer)) {
    throw_bad_input(run.tokenizer + ": missing (the Qwen3 tokenizer; run `make setup` or pass --tokenizer FILE)");
  }
  run.config = load_config(config_path);
  prepare_out(run.out);
  run.jobs = options.jobs > 0 ? options.jobs : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  run.data_dir = (run.out / "data").string();
  run.split_file = (run.out / "split.json").string();
  run.vlm_dir = (run.out / "vlm").string();
  run.bev_dir = (run.out / "bev").string();
  const DemoScale& scale = run.scale;
  run.doc = {{"scale", scale.name}, {"scale_settings", scale_json(scale)}, {"out", run.out.string()},
             {"machine", machine_json()}, {"date", today()}, {"seed", options.seed}, {"config", run.config.name}};

  StageRunner stages(9 + (scale.vision_steps > 0) + (scale.drive_episodes > 0));
  stages.run("simulate",
             std::to_string(scale.loading_sequences) + " loading + " + std::to_string(scale.driving_sequences) +
                 " driving sequences of " + format_fixed(scale.duration_s, 0) + " s",
             [&] { simulate(run); });
  stages.run("index", "sync, discard report and a train/val/test split with both task groups in val and test",
             [&] { index_dataset(run); });
  stages.run("vlm", "a random tiny Qwen3-VL checkpoint with the real Qwen3 tokenizer", [&] { make_vlm(run); });
  if (scale.vision_steps > 0)
    stages.run("vision", std::to_string(scale.vision_steps) + " steps of vision-tower pretraining on the camera labels",
               [&] { pretrain_vision(run); });
  stages.run("bev", std::to_string(scale.bev_steps) + " steps of PointPillars pretraining on /ground_truth/bev",
             [&] { pretrain_bev(run); });
  const std::string steps =
      scale.train_steps > 0 ? std::to_string(scale.train_steps) + " steps" : std::string("config epochs");
  const std::string seeds_text = (run.seeds().size() > 1 ? ", seeds " : ", seed ") + eval::seed_list_text(run.seeds());
  if (run.seeds().size() > 1) run.doc["seeds"] = {{"seeds", run.seeds()}, {"train", nlohmann::json::object()}};
  for (const char* model : kModels)
    stages.run(model, "train (" + steps + ", tiny config" + seeds_text + ")", [&] { train_seeds(run, model); });
  stages.run("eval", "every trained model on the test split, every ablation, the first seed's predictions saved",
             [&] { evaluate_models(run); });
  stages.run("pictures", "BEV + camera views with both paths; per-sequence traces", [&] { draw_pictures(run); });
  if (scale.drive_episodes > 0)
    stages.run("closed_loop",
               std::to_string(scale.drive_episodes) + " episode(s) of " + format_fixed(scale.drive_duration_s, 0) +
                   " s per model, scenario and fault (none, camera blackout from halfway)",
               [&] { drive_models(run); });
  const std::string report = (run.out / "report.md").string();
  stages.run("report", "report.md", [&] {
    run.doc["stages"] = stages.stages_json();
    write_file_atomic(report, eval::demo_report_markdown(run.doc));
  });
  run.doc["stages"] = stages.stages_json();
  run.doc["seconds"] = stages.seconds();
  run.doc["report"] = report;
  write_file_atomic((run.out / "demo.json").string(), run.doc.dump(2) + "\n");
  return run.doc;
}

}  // namespace sensvla::pipeline

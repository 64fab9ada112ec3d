// Vision-tower pretraining on camera labels (see vision_pretrain.h).
#include "vlm/vision_pretrain.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>

#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/progress.h"
#include "core/safetensors.h"
#include "core/splitmix.h"
#include "core/timer.h"
#include "data/split.h"
#include "io/image_codec.h"
#include "io/mcap_reader.h"
#include "io/ros_messages.h"
#include "vlm/image_preprocess.h"
#include "vlm/qwen3vl_config.h"
#include "vlm/vision.h"
#include "vlm/weights.h"

namespace sensvla::vlm {
namespace {

namespace fs = std::filesystem;
constexpr int64_t kClasses = 6;  // sim::Material ids 0..5
const char* const kClassNames[kClasses] = {"none", "ground", "pile", "wall", "dump_target", "rock"};
const char* const kVisualPrefix = "model.visual.";

// One labelled camera frame, ready for the tower.
struct Frame {
  torch::Tensor pixels;  // [N, P] float32
  Grid grid;
  torch::Tensor cls;     // [M, K] float32 class distribution of each token's pixels
  torch::Tensor depth;   // [M] mean log(1 + depth m) over its hit pixels
  torch::Tensor hit;     // [M] share of its pixels that hit something
};

// Pools a 16UC2 label image onto an (mh, mw) token grid.
void pool_labels(const io::msg::Image& l, int64_t mh, int64_t mw, const std::string& where, Frame* f) {
  if (l.encoding != "16UC2" || l.step != l.width * 4 || l.data.size() != size_t(l.step) * l.height || l.width == 0)
    throw_bad_input(where + ": expected a 16UC2 label image (docs/sim.md \"Camera labels\"), got " + l.encoding + " " +
                    std::to_string(l.width) + "x" + std::to_string(l.height));
  std::vector<float> cls(mh * mw * kClasses, 0), depth(mh * mw, 0), hit(mh * mw, 0), count(mh * mw, 0);
  for (uint32_t y = 0; y < l.height; ++y)
    for (uint32_t x = 0; x < l.width; ++x) {
      uint16_t c, d;
      std::memcpy(&c, &l.data[size_t(y) * l.step + 4 * x], 2), std::memcpy(&d, &l.data[size_t(y) * l.step + 4 * x + 2], 2);
      if (c >= kClasses) throw_bad_input(where + ": class id " + std::to_string(c) + " at pixel (" + std::to_string(x) +
                                         ", " + std::to_string(y) + "), expected 0.." + std::to_string(kClasses - 1));
      const int64_t t = (int64_t(y) * mh / l.height) * mw + int64_t(x) * mw / l.width;
      cls[t * kClasses + c] += 1, count[t] += 1;
      if (c) hit[t] += 1, depth[t] += std::log1p(d * 0.01f);
    }
  for (int64_t t = 0; t < mh * mw; ++t) {
    for (int64_t k = 0; k < kClasses; ++k) cls[t * kClasses + k] /= std::max(1.0f, count[t]);
    depth[t] /= std::max(1.0f, hit[t]), hit[t] /= std::max(1.0f, count[t]);
  }
  f->cls = torch::from_blob(cls.data(), {mh * mw, kClasses}).clone();
  f->depth = torch::from_blob(depth.data(), {mh * mw}).clone();
  f->hit = torch::from_blob(hit.data(), {mh * mw}).clone();
}

struct Frames {
  std::vector<Frame> train, val;
  int recordings_without_labels = 0;
};

// Every frame_stride-th (image, labels) pair of both cameras of one recording.
void read_recording(const std::string& path, const PretrainVisionOptions& o, const Qwen3VLConfig& c,
                    std::vector<Frame>* out, int* without) {
  std::map<uint64_t, std::vector<uint8_t>> jpeg[2];
  std::map<uint64_t, io::msg::Image> labels[2];
  const char* topics[4] = {"/sensors/camera_front/image/compressed", "/sensors/camera_rear/image/compressed",
                           "/ground_truth/camera_front/labels", "/ground_truth/camera_rear/labels"};
  io::McapReader::open(path)->read_messages({0, UINT64_MAX, {topics, topics + 4}}, [&](const io::MessageView& m) {
    const int i = int(std::find(topics, topics + 4, m.channel->topic) - topics);
    if (i < 2) {
      auto img = io::decode<io::msg::CompressedImage>(m.data, m.size);
      jpeg[i][io::time_to_ns(img.header.stamp)] = std::move(img.data);
    } else {
      auto img = io::decode<io::msg::Image>(m.data, m.size);
      labels[i - 2][io::time_to_ns(img.header.stamp)] = std::move(img);
    }
  });
  if (labels[0].empty() && labels[1].empty()) return void(++*without);
  const int64_t merge = c.vision.spatial_merge_size;
  for (int cam = 0; cam < 2; ++cam) {
    int64_t k = 0;
    for (const auto& [stamp, label] : labels[cam]) {
      auto it = jpeg[cam].find(stamp);
      if (it == jpeg[cam].end() || k++ % o.frame_stride) continue;
      const std::string where = path + ": " + topics[2 + cam] + " at " + std::to_string(stamp);
      io::RgbImage rgb = io::decode_jpeg(it->second.data(), it->second.size(), where);
      const auto t = torch::from_blob(rgb.pixels.data(), {rgb.height, rgb.width, 3}, torch::kUInt8);
      PreprocessedImage p = preprocess_image(t, c.image, o.max_pixels);
      Frame f;
      f.pixels = p.pixel_values, f.grid = p.grid;
      pool_labels(label, p.grid[1] / merge, p.grid[2] / merge, where, &f);
      out->push_back(std::move(f));
    }
  }
}

Frames read_frames(const PretrainVisionOptions& o, const Qwen3VLConfig& c) {
  if (!fs::is_directory(o.data_dir)) throw_bad_input("--data " + o.data_dir + ": not a directory");
  std::vector<std::string> paths, names;
  for (const auto& e : fs::directory_iterator(o.data_dir))
    if (e.path().extension() == ".mcap") paths.push_back(e.path().string());
  std::sort(paths.begin(), paths.end());
  if (paths.empty()) throw_bad_input("--data " + o.data_dir + ": no .mcap recordings");
  for (const auto& p : paths) names.push_back(fs::path(p).stem().string());
  const auto split = o.split_file.empty()
                         ? data::split_sequences(names, o.val_fraction, o.test_fraction, o.split_seed)
                         : data::load_split_file(o.split_file, names);
  Frames f;
  for (size_t i = 0; i < paths.size(); ++i) {
    const data::Split s = split.at(names[i]);
    if (s == data::Split::Test) continue;  // held out for the report
    read_recording(paths[i], o, c, s == data::Split::Train ? &f.train : &f.val, &f.recordings_without_labels);
  }
  const std::string hint = " (record them with `sensvla simulate --camera-labels`)";
  if (f.train.empty()) throw_bad_input("--data " + o.data_dir + ": no labelled camera frames in the train split" + hint);
  if (f.val.empty()) throw_bad_input("--data " + o.data_dir + ": no labelled camera frames in the val split" + hint);
  return f;
}

// The dense head: merger output [M, Do] -> [M, K + 1] (class logits, log-depth).
struct DenseHeadImpl : torch::nn::Module {
  DenseHeadImpl(int64_t in, int64_t hidden) {
    fc1 = register_module("fc1", torch::nn::Linear(in, hidden));
    fc2 = register_module("fc2", torch::nn::Linear(hidden, kClasses + 1));
  }
  torch::Tensor forward(const torch::Tensor& x) { return fc2(torch::gelu(fc1(x))); }
  torch::nn::Linear fc1{nullptr}, fc2{nullptr};
};
TORCH_MODULE(DenseHead);

// visual.* from the checkpoint into `tower`, float32; strict both ways.
void load_tower(VisionModel& tower, const Checkpoint& ck) {
  torch::NoGradGuard no_grad;
  size_t used = 0;
  for (auto& p : tower->named_parameters()) {
    const std::string key = kVisualPrefix + p.key();
    if (!ck.contains(key)) throw_bad_input(ck.root() + ": missing " + key);
    const torch::Tensor t = ck.tensor(key);
    if (t.sizes() != p.value().sizes())
      throw_bad_input(ck.root() + ": " + key + " has shape " + shape_string(t.sizes().vec()) + ", expected " + shape_string(p.value().sizes().vec()));
    p.value().copy_(t.to(torch::kFloat32));
    p.value().requires_grad_(true);  // the backbone's layers register frozen parameters
    ++used;
  }
  for (const auto& n : ck.names())
    if (n.rfind(kVisualPrefix, 0) == 0 && !tower->named_parameters().contains(n.substr(std::strlen(kVisualPrefix))))
      throw_bad_input(ck.root() + ": " + n + " is not a parameter of the vision tower");
  (void)used;
}

struct Batch {
  torch::Tensor pixels, cls, depth, hit;  // [sum N, P], [sum M, K], [sum M], [sum M]
  std::vector<Grid> grids;
};
Batch make_batch(const std::vector<Frame>& frames, const std::vector<size_t>& pick) {
  std::vector<torch::Tensor> px, cl, de, hi;
  Batch b;
  for (size_t i : pick) {
    const Frame& f = frames[i];
    px.push_back(f.pixels), cl.push_back(f.cls), de.push_back(f.depth), hi.push_back(f.hit), b.grids.push_back(f.grid);
  }
  b.pixels = torch::cat(px), b.cls = torch::cat(cl), b.depth = torch::cat(de), b.hit = torch::cat(hi);
  return b;
}

struct Losses {
  torch::Tensor total, cls, depth;
};
// Soft cross-entropy against each token's class distribution, and smooth-L1
// on log(1 + depth) weighted by the token's share of hit pixels.
Losses losses(const torch::Tensor& out, const Batch& b, double depth_weight) {
  Losses l;
  l.cls = -(b.cls * torch::log_softmax(out.slice(1, 0, kClasses), 1)).sum(1).mean();
  const auto d = torch::smooth_l1_loss(out.select(1, kClasses), b.depth, torch::Reduction::None);
  l.depth = (d * b.hit).sum() / b.hit.sum().clamp_min(1e-6);
  l.total = l.cls + depth_weight * l.depth;
  return l;
}

// Token mIoU (argmax against the majority class) and depth error on tokens
// mostly hitting something, in eval mode over up to val_frames frames.
nlohmann::json validate(VisionModel& tower, DenseHead& head, const std::vector<Frame>& val, int64_t limit) {
  torch::NoGradGuard no_grad;
  tower->eval(), head->eval();
  std::vector<int64_t> inter(kClasses, 0), uni(kClasses, 0);
  double abs_err = 0, rel_err = 0;
  int64_t depth_tokens = 0, tokens = 0;
  const size_t n = std::min<size_t>(val.size(), size_t(std::max<int64_t>(1, limit)));
  for (size_t k = 0; k < n; ++k) {
    const Frame& f = val[k * val.size() / n];
    const auto out = head(tower->forward(f.pixels, {f.grid}).embeds.to(torch::kFloat32));
    const auto pred = out.slice(1, 0, kClasses).argmax(1), truth = f.cls.argmax(1);
    for (int64_t c = 0; c < kClasses; ++c) {
      const auto p = pred == c, t = truth == c;
      inter[c] += (p & t).sum().item<int64_t>(), uni[c] += (p | t).sum().item<int64_t>();
    }
    const auto m = f.hit > 0.5;
    const auto dp = torch::expm1(out.select(1, kClasses).masked_select(m)), dt = torch::expm1(f.depth.masked_select(m));
    abs_err += (dp - dt).abs().sum().item<double>(), rel_err += ((dp - dt).abs() / dt.clamp_min(0.1)).sum().item<double>();
    depth_tokens += dt.numel(), tokens += truth.numel();
  }
  tower->train(), head->train();
  nlohmann::json iou = nlohmann::json::object();
  double sum = 0;
  int present = 0;
  for (int64_t c = 0; c < kClasses; ++c) {
    if (uni[c] == 0) {
      iou[kClassNames[c]] = nullptr;
      continue;
    }
    iou[kClassNames[c]] = double(inter[c]) / uni[c], sum += double(inter[c]) / uni[c], ++present;
  }
  const auto per = [&](double v) { return depth_tokens ? nlohmann::json(v / depth_tokens) : nlohmann::json(nullptr); };
  return {{"mean_iou", present ? sum / present : 0.0}, {"iou", iou}, {"depth_mae_m", per(abs_err)},
          {"depth_abs_rel", per(rel_err)}, {"tokens", tokens}, {"frames", n}};
}

std::vector<NamedTensor> named(torch::nn::Module& m, const std::string& prefix) {
  std::vector<NamedTensor> out;
  for (const auto& p : m.named_parameters()) out.push_back({prefix + p.key(), p.value().detach()});
  return out;
}
void restore(torch::nn::Module& m, const std::string& path) {
  auto file = Checkpoint::open(path);
  torch::NoGradGuard no_grad;
  for (auto& p : m.named_parameters()) p.value().copy_(file.tensor(p.key()));
}

// OUT.checkpoint/: tower, head, AdamW state, step and loss curve.
void save_state(const std::string& dir, VisionModel& tower, DenseHead& head, torch::optim::AdamW& opt, int64_t step,
                const nlohmann::json& curve) {
  replace_dir_atomic(dir, [&](const std::string& staging) {
    save_safetensors(staging + "/tower.safetensors", named(*tower, ""));
    save_safetensors(staging + "/head.safetensors", named(*head, ""));
    torch::save(opt, staging + "/adamw.pt");
    write_file_atomic(staging + "/state.json", nlohmann::json{{"step", step}, {"curve", curve}}.dump());
  });
}

double lr_at(const PretrainVisionOptions& o, int64_t step) {
  const double warm = std::max(1.0, 0.05 * o.steps);
  if (step < warm) return o.lr * (step + 1) / warm;
  const double s = (step - warm) / std::max(1.0, o.steps - warm);
  return o.lr * (0.05 + 0.95 * 0.5 * (1 + std::cos(M_PI * s)));
}

// OUT: every file of VLM_DIR but its weights, and one model.safetensors with
// the trained visual.* in the checkpoint's dtypes.
void write_output(const PretrainVisionOptions& o, const Checkpoint& ck, VisionModel& tower, const nlohmann::json& summary) {
  replace_dir_atomic(o.out_dir, [&](const std::string& staging) {
    for (const auto& e : fs::directory_iterator(o.vlm_dir)) {
      const std::string name = e.path().filename().string();
      if (!e.is_regular_file() || e.path().extension() == ".safetensors" || name == "model.safetensors.index.json") continue;
      fs::copy_file(e.path(), staging + "/" + name);
    }
    std::map<std::string, torch::Tensor> trained;
    for (const auto& p : tower->named_parameters()) trained[kVisualPrefix + p.key()] = p.value().detach();
    std::vector<NamedTensor> all;
    for (const auto& n : ck.names()) {
      const torch::Tensor t = ck.tensor(n);
      auto it = trained.find(n);
      all.push_back({n, it == trained.end() ? t : it->second.to(t.scalar_type())});
    }
    save_safetensors(staging + "/model.safetensors", all, {{"format", "pt"}});
    write_file_atomic(staging + "/metrics.json", summary.dump(2) + "\n");
  });
}

void check_options(const PretrainVisionOptions& o) {
  if (o.steps <= 0) throw_bad_input("--steps: expected a positive integer, got " + std::to_string(o.steps));
  if (o.batch <= 0) throw_bad_input("--batch: expected a positive integer, got " + std::to_string(o.batch));
  if (!(o.lr > 0)) throw_bad_input("--lr: expected a positive number, got " + std::to_string(o.lr));
  if (o.frame_stride <= 0) throw_bad_input("--frame-stride: expected a positive integer, got " + std::to_string(o.frame_stride));
  if (o.checkpoint_every < 0) throw_bad_input("--checkpoint-every: expected 0 or more, got " + std::to_string(o.checkpoint_every));
  if (o.out_dir.empty() || fs::path(o.out_dir) == fs::path(o.vlm_dir)) throw_bad_input("--out: expected a directory other than --vlm");
  if (!fs::is_regular_file(o.vlm_dir + "/config.json")) throw_bad_input("--vlm " + o.vlm_dir + ": no config.json (expected a Hugging Face Qwen3-VL directory)");
  if (o.resume && !fs::is_regular_file(o.out_dir + ".checkpoint/state.json"))
    throw_bad_input("--resume: no training state in " + o.out_dir + ".checkpoint/");
}

}  // namespace

nlohmann::json pretrain_vision(const PretrainVisionOptions& o) {
  Stopwatch total;
  check_options(o);
  if (o.threads > 0) torch::set_num_threads(o.threads);
  const Qwen3VLConfig config = load_qwen3vl_config(o.vlm_dir);
  const Checkpoint ck = Checkpoint::open(o.vlm_dir);
  torch::manual_seed(o.seed);
  VisionModel tower(config.vision, torch::TensorOptions().dtype(torch::kFloat32));
  load_tower(tower, ck);
  DenseHead head(config.vision.out_hidden_size, o.head_hidden);
  const Frames frames = read_frames(o, config);
  const double load_s = total.seconds();
  std::vector<torch::Tensor> params;
  for (auto& p : tower->parameters()) params.push_back(p);
  for (auto& p : head->parameters()) params.push_back(p);
  torch::optim::AdamW opt(params, torch::optim::AdamWOptions(o.lr).weight_decay(0.01));
  nlohmann::json curve = nlohmann::json::array();
  int64_t step = 0;
  const std::string state_dir = o.out_dir + ".checkpoint";
  // "Before" is the tower as loaded (and the head as initialised), also when resuming.
  Stopwatch val_watch;
  const nlohmann::json before = validate(tower, head, frames.val, o.val_frames);
  double val_s = val_watch.seconds();
  if (o.resume) {
    restore(*tower, state_dir + "/tower.safetensors"), restore(*head, state_dir + "/head.safetensors");
    torch::load(opt, state_dir + "/adamw.pt");
    const auto s = nlohmann::json::parse(read_file(state_dir + "/state.json"));
    step = s.at("step").get<int64_t>(), curve = s.at("curve");
  }
  const int64_t resumed_from = step;
  ProgressOptions po;
  po.unit = "step", po.quiet = o.quiet;
  Progress bar("pretrain-vision", o.steps, po);
  bar.set(step);
  Stopwatch train_watch;
  for (; step < o.steps; ++step) {
    std::vector<size_t> pick;
    for (int64_t k = 0; k < o.batch; ++k)  // order from (seed, step) alone, so a resumed run draws the same frames
      pick.push_back(size_t(splitmix64(o.seed * 0x9e3779b97f4a7c15ull + uint64_t(step) * 1000003ull + k) % frames.train.size()));
    const Batch b = make_batch(frames.train, pick);
    for (auto& g : opt.param_groups()) static_cast<torch::optim::AdamWOptions&>(g.options()).lr(lr_at(o, step));
    const Losses l = losses(head(tower->forward(b.pixels, b.grids).embeds), b, o.depth_weight);
    opt.zero_grad();
    l.total.backward();
    opt.step();
    curve.push_back({{"step", step}, {"total", l.total.item<double>()}, {"cls", l.cls.item<double>()},
                     {"depth", l.depth.item<double>()}});
    bar.set_postfix("loss " + std::to_string(l.total.item<double>()).substr(0, 5));
    bar.advance();
    if (o.checkpoint_every > 0 && (step + 1) % o.checkpoint_every == 0 && step + 1 < o.steps)
      save_state(state_dir, tower, head, opt, step + 1, curve);
  }
  bar.finish();
  const double train_s = train_watch.seconds();
  val_watch = Stopwatch();
  const nlohmann::json after = validate(tower, head, frames.val, o.val_frames);
  val_s += val_watch.seconds();
  auto mean_of = [&](size_t from, size_t to) {
    double s = 0;
    for (size_t i = from; i < to; ++i) s += curve[i]["total"].get<double>();
    return to > from ? s / double(to - from) : 0.0;
  };
  const size_t n = curve.size(), w = std::max<size_t>(1, std::min<size_t>(10, n / 4));
  nlohmann::json summary = {
      {"steps", o.steps}, {"batch", o.batch}, {"lr", o.lr}, {"seed", o.seed}, {"vlm", o.vlm_dir}, {"out", o.out_dir},
      {"classes", std::vector<std::string>(kClassNames, kClassNames + kClasses)},
      {"frames", {{"train", frames.train.size()}, {"val", frames.val.size()},
                  {"recordings_without_labels", frames.recordings_without_labels}}},
      {"tokens_per_frame", frames.train.front().cls.size(0)},
      {"loss", {{"first", mean_of(0, w)}, {"last", mean_of(n - w, n)}, {"curve", curve}}},
      {"val", after}, {"val_before", before}, {"resumed_from", resumed_from},
      {"seconds", {{"load", load_s}, {"train", train_s}, {"validation", val_s}, {"total", total.seconds()}}}};
  write_output(o, ck, tower, summary);
  std::error_code ec;
  fs::remove_all(state_dir, ec);
  return summary;
}

}  // namespace sensvla::vlm

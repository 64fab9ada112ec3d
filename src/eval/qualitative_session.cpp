// VizSession and the PNG writers of qualitative.h: which sample a user
// means, assembling it from its recording, running the policy on it, and
// collecting what the pictures show.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "core/error.h"
#include "core/progress.h"
#include "data/assembler.h"
#include "data/sync.h"
#include "eval/metrics.h"
#include "eval/qualitative.h"
#include "policy/checkpoint.h"
#include "policy/observation.h"

namespace sensvla::eval {
namespace {

bool all_digits(const std::string& s) {
  return !s.empty() &&
         std::all_of(s.begin(), s.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); });
}

nlohmann::json chunk_json(const std::vector<float>& chunk) {
  nlohmann::json rows = nlohmann::json::array();
  for (size_t k = 0; k < chunk.size() / kActionDim; ++k)
    rows.push_back(std::vector<float>(chunk.begin() + static_cast<std::ptrdiff_t>(k * kActionDim),
                                      chunk.begin() + static_cast<std::ptrdiff_t>((k + 1) * kActionDim)));
  return rows;
}

}  // namespace

bool parse_sample_id(const std::string& id, std::string* sequence, int64_t* t0_ns) {
  const size_t at = id.rfind('@');
  if (at == std::string::npos || at == 0 || at + 1 >= id.size()) return false;
  const std::string digits = id.substr(at + 1);
  if (!all_digits(digits[0] == '-' ? digits.substr(1) : digits)) return false;
  try {
    *t0_ns = static_cast<int64_t>(std::stoll(digits));
  } catch (const std::out_of_range&) {
    return false;
  }
  *sequence = id.substr(0, at);
  return true;
}

VizSession::VizSession(const VizOptions& options) : options_(options) {
  const policy::PolicyState state = policy::read_policy_state(options.checkpoint_dir);
  const policy::ViewSize views = policy::training_view_size(state.json, options.checkpoint_dir + "/state.json");
  view_width_ = views.width, view_height_ = views.height;
  model_ = policy::model_kind_name(state.kind);
  policy_ = std::make_unique<policy::Policy>(policy::Policy::load(options.checkpoint_dir, options.device));

  data::DatasetOptions d;
  d.dir = options.data_dir;
  d.config = state.config.data;
  d.split_file = options.split_file;
  d.use_cache = options.use_cache;
  d.quiet = options.quiet;
  dataset_ = std::make_unique<data::Dataset>(d);
  checked_.resize(dataset_->sequences().size());
  if (options.allow_other_data) return;
  if (dataset_->samples(data::Split::Train).empty())
    throw_bad_input(options.data_dir +
                    ": no training split to check the checkpoint's statistics against; pass --allow-other-data");
  const std::string diff = policy::norm_stats_difference(state.stats, dataset_->compute_stats());
  if (!diff.empty())
    throw_bad_input(
        options.checkpoint_dir + "/state.json: " + diff +
        " (the checkpoint was trained on other data or another split; pass --allow-other-data to draw anyway)");
}

VizSession::~VizSession() = default;

int VizSession::find_sequence(const std::string& name) const {
  const auto& seqs = dataset_->sequences();
  for (size_t i = 0; i < seqs.size(); ++i) {
    if (seqs[i].name != name) continue;
    if (seqs[i].kept.empty())
      throw_bad_input(seqs[i].path + ": sequence '" + name + "' has no usable samples (" +
                      std::to_string(seqs[i].ticks.size()) + " ticks, all discarded; see `sensvla index`)");
    return static_cast<int>(i);
  }
  std::string known;
  for (size_t i = 0; i < seqs.size() && i < 8; ++i) known += (i ? ", " : "") + seqs[i].name;
  if (seqs.size() > 8) known += ", ...";
  throw_bad_input(options_.data_dir + ": no sequence '" + name + "' (sequences: " + known + ")");
}

data::SampleRef VizSession::find_sample(const std::string& spec) const {
  if (all_digits(spec)) {
    const auto val = dataset_->samples(data::Split::Val);
    const size_t index = spec.size() > 12 ? SIZE_MAX : static_cast<size_t>(std::stoll(spec));
    if (index >= val.size())
      throw_bad_input("--sample " + spec + ": the validation split has " + std::to_string(val.size()) +
                      " samples (indices 0.." + std::to_string(static_cast<int64_t>(val.size()) - 1) + ")");
    return val[index];
  }
  std::string name;
  int64_t t0 = 0;
  if (!parse_sample_id(spec, &name, &t0))
    throw_bad_input("--sample '" + spec +
                    "': expected a sample id SEQUENCE@T0_NS or an index into the validation split");
  const int seq = find_sequence(name);
  const auto& kept = dataset_->sequences()[static_cast<size_t>(seq)].kept;
  const auto it = std::lower_bound(kept.begin(), kept.end(), t0);
  if (it != kept.end() && *it == t0) return {seq, t0, it - kept.begin()};
  for (const auto& tick : dataset_->sequences()[static_cast<size_t>(seq)].ticks)
    if (tick.t0_ns == t0)
      throw_bad_input("--sample " + spec + ": that tick was discarded (" + data::discard_name(tick.reason) + ")");
  throw_bad_input("--sample " + spec + ": no command tick of '" + name + "' at t0 " + std::to_string(t0) + " ns");
}

data::SampleRef VizSession::find_time(const std::string& spec) const {
  const size_t colon = spec.rfind(':');
  double t = 0;
  size_t used = 0;
  try {
    if (colon == std::string::npos || colon == 0) throw std::invalid_argument("no ':'");
    t = std::stod(spec.substr(colon + 1), &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || colon + 1 + used != spec.size() || !std::isfinite(t))
    throw_bad_input("--time '" + spec + "': expected SEQUENCE:SECONDS, e.g. seq_0001:4.2");
  const int seq = find_sequence(spec.substr(0, colon));
  const auto& s = dataset_->sequences()[static_cast<size_t>(seq)];
  const int64_t want = s.ticks.front().t0_ns + data::seconds_ns(t);
  const int64_t k = data::nearest(s.kept, want);
  const double off = static_cast<double>(s.kept[static_cast<size_t>(k)] - want) * 1e-9;
  if (std::abs(off) > 1.0) {
    char buf[200];
    std::snprintf(buf, sizeof buf, ": the nearest usable sample is %.2f s away (kept ticks span %.2f..%.2f s)", off,
                  seconds_from_start(seq, s.kept.front()), seconds_from_start(seq, s.kept.back()));
    throw_bad_input("--time " + spec + buf);
  }
  return {seq, s.kept[static_cast<size_t>(k)], k};
}

double VizSession::seconds_from_start(int sequence, int64_t t0) const {
  return static_cast<double>(t0 - dataset_->sequences()[static_cast<size_t>(sequence)].ticks.front().t0_ns) * 1e-9;
}

const data::Recording& VizSession::checked_recording(int sequence) {
  auto& r = checked_[static_cast<size_t>(sequence)];
  if (!r) {
    auto rec = dataset_->recording(sequence);
    policy::check_control_rate(*rec, policy_->config().data, options_.checkpoint_dir);
    r = rec;
  }
  return *r;
}

SampleScene VizSession::scene(const data::SampleRef& ref) {
  const data::Recording& rec = checked_recording(ref.sequence);
  data::SampleAssembler assembler(dataset_->recording(ref.sequence), policy_->config().data);
  data::Sample sample;
  assembler.assemble(ref.t0, &sample, /*with_lidar=*/true);
  policy::prepare_views(sample, {view_width_, view_height_});
  const policy::ActionChunk chunk = policy_->act(policy::observation_from_sample(sample));

  SampleScene s;
  s.sequence = sample.sequence;
  s.sample_id = sample_id(sample.sequence, sample.t0_ns);
  s.prompt = sample.prompt;
  s.model = model_;
  s.t_s = seconds_from_start(ref.sequence, ref.t0);
  s.points = std::move(sample.points);
  if (sample.cameras_present) s.views = sample.cameras;
  s.truth = sample.actions;
  s.predicted = chunk.values;
  s.lidar_in_base = data::frame_pose(rec, rec.lidar_frame[0]);
  if (!rec.joints.stamps.empty())
    s.articulation = rec.joints.values[static_cast<size_t>(data::nearest(rec.joints.stamps, ref.t0))].articulation;
  return s;
}

SequenceTrace VizSession::trace(int sequence, int step, int every) {
  const auto& cfg = policy_->config().data;
  if (step < 0 || step >= cfg.chunk_length)
    throw_bad_input("--step " + std::to_string(step) + ": expected a horizon step in 0.." +
                    std::to_string(cfg.chunk_length - 1));
  if (every < 1) throw_bad_input("--every " + std::to_string(every) + ": expected at least 1");
  checked_recording(sequence);
  const auto& s = dataset_->sequences()[static_cast<size_t>(sequence)];
  data::SampleAssembler assembler(dataset_->recording(sequence), cfg);
  SequenceTrace t;
  t.sequence = s.name, t.model = model_, t.step = step;
  t.step_s = static_cast<double>(step * cfg.chunk_stride) / cfg.control_hz;
  ProgressOptions po;
  po.unit = "samples";
  po.quiet = options_.quiet;
  Progress progress("viz " + s.name, static_cast<int64_t>((s.kept.size() + every - 1) / every), po);
  const bool lidar = policy_->uses_lidar();
  for (size_t k = 0; k < s.kept.size(); k += static_cast<size_t>(every)) {
    data::Sample sample;
    assembler.assemble(s.kept[k], &sample, lidar);
    policy::prepare_views(sample, {view_width_, view_height_});
    const policy::ActionChunk chunk = policy_->act(policy::observation_from_sample(sample));
    std::array<double, kActionDim> truth{}, pred{};
    for (int d = 0; d < kActionDim; ++d) {
      truth[static_cast<size_t>(d)] = sample.actions[static_cast<size_t>(step * kActionDim + d)];
      pred[static_cast<size_t>(d)] = chunk.at(step, d);
    }
    t.t_s.push_back(seconds_from_start(sequence, s.kept[k]) + t.step_s);
    t.truth.push_back(truth);
    t.predicted.push_back(pred);
    progress.advance();
  }
  progress.finish();
  return t;
}

nlohmann::json render_sample_png(VizSession& session, const data::SampleRef& ref, const std::string& png_path) {
  const SampleScene scene = session.scene(ref);
  const BevStyle style = bev_style_for(session.config().lidar);
  SampleLayout l;
  const viz::Canvas canvas = render_sample(scene, style, &l);
  canvas.save_png(png_path);
  const nlohmann::json layout = {
      {"bev", {l.bev_x, l.bev_y, l.bev_width, l.bev_height}},
      {"area_m", {style.x_min, style.x_max, style.y_min, style.y_max}},
      {"pixels_per_metre", style.pixels_per_metre},
      {"views", {{l.view_x[0], l.view_y[0], l.view_scale[0]}, {l.view_x[1], l.view_y[1], l.view_scale[1]}}}};
  const PathErrors e = path_errors(scene.truth, scene.predicted);
  nlohmann::json views = nlohmann::json::array();
  for (const auto& v : scene.views) views.push_back({v.width, v.height});
  return {{"out", png_path},
          {"sample", scene.sample_id},
          {"sequence", scene.sequence},
          {"split", data::split_name(session.dataset().split_of(ref.sequence))},
          {"t_s", scene.t_s},
          {"t0_ns", ref.t0},
          {"prompt", scene.prompt},
          {"model", scene.model},
          {"points", scene.points.size() / 5},
          {"views", views},
          {"truth", chunk_json(scene.truth)},
          {"predicted", chunk_json(scene.predicted)},
          {"fde_m", e.fde},
          {"ade_m", e.ade},
          {"width", canvas.width()},
          {"height", canvas.height()},
          {"layout", layout}};
}

nlohmann::json render_sequence_png(VizSession& session, int sequence, const std::string& png_path, int step,
                                   int every) {
  const SequenceTrace trace = session.trace(sequence, step, every);
  const viz::Canvas canvas = render_sequence(trace);
  canvas.save_png(png_path);
  nlohmann::json rmse = nlohmann::json::object();
  for (int d = 0; d < kActionDim; ++d) {
    double se = 0;
    for (size_t i = 0; i < trace.t_s.size(); ++i)
      se += std::pow(trace.predicted[i][static_cast<size_t>(d)] - trace.truth[i][static_cast<size_t>(d)], 2);
    rmse[kActionNames[static_cast<size_t>(d)]] = std::sqrt(se / static_cast<double>(trace.t_s.size()));
  }
  return {{"out", png_path},         {"sequence", trace.sequence},  {"model", trace.model}, {"step", trace.step},
          {"step_s", trace.step_s},  {"samples", trace.t_s.size()}, {"every", every},       {"rmse", rmse},
          {"width", canvas.width()}, {"height", canvas.height()}};
}

}  // namespace sensvla::eval

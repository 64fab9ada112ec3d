// Qualitative pictures of SPEC §7 (`sensvla viz`, the demo's report):
//
//  - one sample: a top-down BEV of the fused cloud in the lidar_front frame
//    (points coloured by height, metric grid, scale bar, the machine's
//    outline) with the ground-truth 2 s ego path in green and the predicted
//    path in red, beside the front and rear views the policy saw, under a
//    caption (sequence, time, task prompt, model);
//  - one sequence: per-component prediction-vs-truth traces (vx, steer, dx,
//    dy, arm_rate, bucket_rate) of one horizon step over the whole sequence,
//    six charts in one PNG.
//
// Drawing (render_sample, render_sequence) is separate from running the
// model (VizSession), so the pictures can be tested on hand-made scenes.
//
// Conventions where they bite:
//  - The ego path is the running sum of the chunk's (dx, dy): A + 1 points
//    from (0, 0), in base_link at t0 (SPEC §1). It is drawn in the BEV frame
//    (lidar_front at t0) through the static extrinsics, on the ground (z = 0
//    of base_link).
//  - BEV pixels: x (forward) points up, y (left) points left. A lidar_front
//    point (x, y) has panel coordinates u = (y_max - y) * ppm (column),
//    v = (x_max - x) * ppm (row) and covers pixel (floor(u), floor(v)).
//  - Height colour: height above the base_link ground plane (z of the point
//    moved into base_link), ramped linearly over [height_lo, height_hi]
//    through the anchors of kHeightRamp (clamped outside); points above
//    height_cut (tunnel roofs, which would hide everything beneath) are
//    left out; higher points are drawn over lower ones.
//  - Camera panels show the exact pixels the policy got (after the
//    training resize), enlarged by a whole factor with nearest neighbour.
//  - Sequence traces plot, for horizon step k, the true and predicted value
//    of step k against the time that step refers to, t0 + k * chunk_stride
//    ticks, in seconds from the sequence's first command tick.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "core/config.h"
#include "data/dataset.h"
#include "data/geometry.h"
#include "io/image_codec.h"
#include "policy/policy.h"
#include "viz/canvas.h"
#include "viz/plot.h"

namespace sensvla::eval {

// ---------------------------------------------------------------- drawing

struct BevStyle {
  double x_min = -19.2, x_max = 32.0, y_min = -12.8, y_max = 12.8;  // area shown, lidar_front metres
  double pixels_per_metre = 10;
  double height_lo = 0.0, height_hi = 4.0;  // colour ramp over height above ground, m (piles, trucks, walls)
  double height_cut = 4.5;                  // points higher than this are left out, m
  double grid_m = 5;                        // grid spacing, m
};

// The area the BEV encoder covers (config.lidar), at a scale that makes the
// panel about 560 pixels tall (between 4 and 20 pixels per metre).
BevStyle bev_style_for(const LidarConfig& lidar);

// Height ramp anchors at 0, 1/4, 1/2, 3/4 and 1 of [height_lo, height_hi]:
// blue, light blue, pale cyan, near-white, yellow (no green or red, which
// the paths use).
extern const std::array<viz::Color, 5> kHeightRamp;
viz::Color height_color(double height, const BevStyle& style);

// Panel coordinates of a lidar_front point (see the conventions above).
struct BevPoint {
  double u = 0, v = 0;
};
BevPoint bev_point(const BevStyle& style, double x, double y);

constexpr viz::Color kTruthColor = viz::colors::kGreen, kPredictedColor = viz::colors::kRed;
constexpr viz::Color kBevBackground{22, 24, 30}, kMachineColor{255, 255, 255};

// (A + 1) path points (x, y) in base_link at t0 from an (A, 6) chunk.
std::vector<std::array<double, 2>> ego_path(const std::vector<float>& chunk);

// Rollout errors of a predicted chunk's path against the true one (SPEC §7):
// FDE = distance of the end points, ADE = mean distance over steps 1..A, m.
struct PathErrors {
  double fde = 0, ade = 0;
};
PathErrors path_errors(const std::vector<float>& truth, const std::vector<float>& predicted);

// Everything one sample picture shows, in physical units.
struct SampleScene {
  std::string sequence, sample_id, prompt;
  std::string model;                  // "sensvla" | "baseline" ("" when no prediction)
  double t_s = 0;                     // seconds from the sequence's first command tick
  std::vector<float> points;          // (N, 5) lidar_front at t0, data::Sample layout
  std::array<io::RgbImage, 2> views;  // front, rear as the policy saw them; empty = absent
  std::vector<float> truth;           // (A, 6) SPEC §1 order
  std::vector<float> predicted;       // (A, 6), or empty
  data::Pose lidar_in_base;           // T_base_lf: extrinsics of lidar_front
  double articulation = 0;            // rad at t0 (front body of the outline)
};

// Where render_sample put its panels (canvas pixels), for tests and callers
// that annotate further.
struct SampleLayout {
  int bev_x = 0, bev_y = 0, bev_width = 0, bev_height = 0;
  int detail_x = 0, detail_y = 0;                       // the detail panel, kDetailWidth x bev_height
  BevStyle detail;                                      // its area and scale
  std::array<int, 2> view_x{}, view_y{}, view_scale{};  // scale 0: the view was absent
  int points_drawn = 0;
};

// The picture: caption; the BEV panel over `style`'s area; a detail panel
// of the same height and kDetailWidth pixels around the machine and both
// paths (detail_style); the front and rear views; a height legend.
viz::Canvas render_sample(const SampleScene& scene, const BevStyle& style, SampleLayout* layout = nullptr);

constexpr int kDetailWidth = 240;
// The detail panel's area: the bounding box of the machine outline and the
// paths in lidar_front, padded by 2 m, centred, at the largest whole scale
// (between full.pixels_per_metre and 40 px/m) at which it fits width x height.
BevStyle detail_style(const SampleScene& scene, const BevStyle& full, int width, int height);

// Per-component traces of one horizon step over a sequence.
struct SequenceTrace {
  std::string sequence, model;
  int step = 0;             // horizon step plotted, 0..A-1
  double step_s = 0;        // its offset from t0, s
  std::vector<double> t_s;  // (S) time of the plotted step, s from the sequence's first command tick
  std::vector<std::array<double, kActionDim>> truth, predicted;  // (S)
};

// Six charts (3 rows x 2 columns, SPEC order) under a caption; `frames`
// receives each chart's frame (component order).
viz::Canvas render_sequence(const SequenceTrace& trace, std::vector<viz::ChartFrame>* frames = nullptr);

// ------------------------------------------------------- running the model

struct VizOptions {
  std::string checkpoint_dir, data_dir;
  std::string split_file;  // "" = the checkpoint's hash split
  std::string device = "cpu";
  bool allow_other_data = false;  // accept data whose training statistics differ from the checkpoint's
  bool use_cache = true;          // the dataset index cache in DATA/index/
  bool quiet = true;              // no progress bars
};

// A checkpoint and the dataset, loaded once for any number of pictures.
// The dataset is indexed with the checkpoint's data config and split;
// BadInput when the checkpoint is unusable, or its statistics differ from
// the data's training split (unless allow_other_data), or a recording's
// command rate differs from the checkpoint's control rate.
class VizSession {
 public:
  explicit VizSession(const VizOptions& options);
  ~VizSession();

  const data::Dataset& dataset() const { return *dataset_; }
  policy::Policy& policy() { return *policy_; }
  const std::string& model() const { return model_; }
  const Config& config() const { return policy_->config(); }

  // `spec`: a sample id (eval::sample_id, "SEQ@T0_NS") of a kept tick of any
  // split, or a decimal index into the validation split's samples.
  data::SampleRef find_sample(const std::string& spec) const;
  // `spec`: "SEQ:T", T seconds from the sequence's first command tick; the
  // nearest kept tick (BadInput when it is more than 1 s away).
  data::SampleRef find_time(const std::string& spec) const;
  // Index into dataset().sequences(); BadInput for an unknown name or one
  // without kept samples.
  int find_sequence(const std::string& name) const;
  double seconds_from_start(int sequence, int64_t t0) const;

  // Assembles the sample, runs the policy on it, and collects the scene.
  SampleScene scene(const data::SampleRef& ref);
  // Runs the policy at every `every`-th kept tick of a sequence.
  SequenceTrace trace(int sequence, int step = 0, int every = 1);

 private:
  const data::Recording& checked_recording(int sequence);

  VizOptions options_;
  std::unique_ptr<policy::Policy> policy_;
  std::unique_ptr<data::Dataset> dataset_;
  std::string model_;
  int view_width_ = 0, view_height_ = 0;                         // the training resize (0: none)
  std::vector<std::shared_ptr<const data::Recording>> checked_;  // recordings whose rate was checked
};

// Inverse of eval::sample_id: false when `id` is not "SEQ@T0_NS" (split at
// the last '@'; T0_NS an optional '-' and decimal digits fitting int64).
bool parse_sample_id(const std::string& id, std::string* sequence, int64_t* t0_ns);

// One sample's picture written atomically as PNG; returns a summary
// {"out", "sample", "sequence", "split", "t_s", "t0_ns", "prompt", "model",
//  "points", "views": [[w, h], [w, h]], "truth": (A, 6), "predicted": (A, 6),
//  "fde_m", "ade_m", "width", "height", "layout": {"bev": [x, y, w, h],
//  "area_m": [x_min, x_max, y_min, y_max], "pixels_per_metre",
//  "views": [[x, y, scale], [x, y, scale]]}} (pixels of the PNG).
nlohmann::json render_sample_png(VizSession& session, const data::SampleRef& ref, const std::string& png_path);
// A sequence's traces written atomically as PNG; returns
// {"out", "sequence", "model", "step", "samples", "rmse": {component: value}, "width", "height"}.
nlohmann::json render_sequence_png(VizSession& session, int sequence, const std::string& png_path, int step = 0,
                                   int every = 1);

}  // namespace sensvla::eval

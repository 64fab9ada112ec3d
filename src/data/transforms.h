// Sample transforms for training and the SPEC §7 ablations, applied in a
// fixed order as a list of small steps (STYLE.md "Data and pipeline"):
//
//   resize (bilinear, to image_width x image_height)
//   -> img-blur (Gaussian, sigma in pixels)         -> no-cam (views removed)
//   -> history step dropout (each step w.p. p)      -> history full dropout (w.p. q)
//   -> no-state-hist (history masked)               -> normalise (z-space)
//
// Dropped history steps and a masked history are zeroed and flagged in
// history_keep / history_present, so the model can mask them; normalisation
// runs last and leaves masked values at 0 in z-space. Randomness comes from
// the generator handed to each step (the loader seeds it from seed, epoch
// and sample position, so a resumed run sees the same draws). Torch-free.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "core/norm_stats.h"
#include "data/sample.h"

namespace sensvla::data {

struct TransformOptions {
  int image_width = 0, image_height = 0;  // 0: keep the recorded size
  double blur_sigma = 0;                  // > 0: img-blur
  bool no_cam = false;
  bool no_state_hist = false;
  double history_step_dropout = 0;  // training: per-step drop probability
  double history_full_dropout = 0;  // training: whole-history drop probability
  bool normalize = true;            // needs statistics
};

using Rng = std::mt19937_64;
struct Transform {
  std::string name;
  std::function<void(Sample&, Rng&)> apply;
};

// The steps `options` ask for, in the documented order. `stats` is required
// when options.normalize is set (BadInput otherwise).
std::vector<Transform> make_pipeline(const TransformOptions& options, std::shared_ptr<const NormStats> stats);
void run_pipeline(const std::vector<Transform>& pipeline, Sample& sample, Rng& rng);

// The individual steps.
void resize_images(Sample& s, int width, int height);
void blur_images(Sample& s, double sigma);
void drop_cameras(Sample& s);
void drop_history_steps(Sample& s, double p, Rng& rng);
void drop_history(Sample& s, double p, Rng& rng);
void mask_history(Sample& s);
void normalize_sample(Sample& s, const NormStats& stats);    // physical -> z-space
void denormalize_sample(Sample& s, const NormStats& stats);  // z-space -> physical (masked steps stay 0)

// Bilinear resize / separable Gaussian blur of one RGB image (references for the tests
// are in tests/data).
io::RgbImage resize_bilinear(const io::RgbImage& in, int width, int height);
void gaussian_blur(io::RgbImage& image, double sigma);

}  // namespace sensvla::data

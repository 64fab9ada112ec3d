// Sample transforms (see transforms.h).
#include "data/transforms.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace sensvla::data {

io::RgbImage resize_bilinear(const io::RgbImage& in, int width, int height) {
  io::RgbImage out{width, height, std::vector<uint8_t>(size_t(width) * height * 3)};
  // Pixel centres aligned (half-pixel offsets), as OpenCV's INTER_LINEAR does.
  const double sx = static_cast<double>(in.width) / width, sy = static_cast<double>(in.height) / height;
  for (int y = 0; y < height; ++y) {
    const double fy = std::clamp((y + 0.5) * sy - 0.5, 0.0, in.height - 1.0);
    const int y0 = static_cast<int>(fy), y1 = std::min(y0 + 1, in.height - 1);
    const double v = fy - y0;
    for (int x = 0; x < width; ++x) {
      const double fx = std::clamp((x + 0.5) * sx - 0.5, 0.0, in.width - 1.0);
      const int x0 = static_cast<int>(fx), x1 = std::min(x0 + 1, in.width - 1);
      const double u = fx - x0;
      for (int c = 0; c < 3; ++c) {
        auto px = [&](int yy, int xx) { return static_cast<double>(in.pixels[(size_t(yy) * in.width + xx) * 3 + c]); };
        const double top = px(y0, x0) + u * (px(y0, x1) - px(y0, x0));
        const double bottom = px(y1, x0) + u * (px(y1, x1) - px(y1, x0));
        out.pixels[(size_t(y) * width + x) * 3 + c] = static_cast<uint8_t>(std::lround(top + v * (bottom - top)));
      }
    }
  }
  return out;
}

void gaussian_blur(io::RgbImage& image, double sigma) {
  const int radius = std::max(1, static_cast<int>(std::ceil(3 * sigma)));
  std::vector<double> k(2 * radius + 1);
  double sum = 0;
  for (int i = -radius; i <= radius; ++i) sum += k[i + radius] = std::exp(-0.5 * i * i / (sigma * sigma));
  for (double& w : k) w /= sum;
  const int w = image.width, h = image.height;
  std::vector<double> tmp(size_t(w) * h * 3);
  // Horizontal then vertical pass; borders replicate the edge pixel.
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < 3; ++c) {
        double acc = 0;
        for (int i = -radius; i <= radius; ++i)
          acc += k[i + radius] * image.pixels[(size_t(y) * w + std::clamp(x + i, 0, w - 1)) * 3 + c];
        tmp[(size_t(y) * w + x) * 3 + c] = acc;
      }
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < 3; ++c) {
        double acc = 0;
        for (int i = -radius; i <= radius; ++i) acc += k[i + radius] * tmp[(size_t(std::clamp(y + i, 0, h - 1)) * w + x) * 3 + c];
        image.pixels[(size_t(y) * w + x) * 3 + c] = static_cast<uint8_t>(std::clamp(std::lround(acc), 0L, 255L));
      }
}

void resize_images(Sample& s, int width, int height) {
  for (auto& img : s.cameras)
    if (!img.pixels.empty() && (img.width != width || img.height != height)) img = resize_bilinear(img, width, height);
}

void blur_images(Sample& s, double sigma) {
  for (auto& img : s.cameras)
    if (!img.pixels.empty()) gaussian_blur(img, sigma);
}

void drop_cameras(Sample& s) {
  for (auto& img : s.cameras) img = io::RgbImage{};
  s.cameras_present = false;
}

void drop_history_steps(Sample& s, double p, Rng& rng) {
  std::bernoulli_distribution drop(p);
  for (size_t k = 0; k < s.history_keep.size(); ++k) {
    if (!drop(rng)) continue;
    s.history_keep[k] = 0;
    std::fill_n(s.history.begin() + k * kStateDim, kStateDim, 0.f);
  }
}

void mask_history(Sample& s) {
  std::fill(s.history.begin(), s.history.end(), 0.f);
  std::fill(s.history_keep.begin(), s.history_keep.end(), 0);
  s.history_present = false;
}

void drop_history(Sample& s, double p, Rng& rng) {
  if (std::bernoulli_distribution(p)(rng)) mask_history(s);
}

namespace {

void check_sizes(const Sample& s, const NormStats& stats) {
  if (stats.state.size() != kStateDim || stats.action.size() != kActionDim)
    throw_bad_input("normalisation statistics: expected " + std::to_string(kStateDim) + " state and " +
                    std::to_string(kActionDim) + " action components, got " + std::to_string(stats.state.size()) +
                    " and " + std::to_string(stats.action.size()));
  if (s.actions.size() % kActionDim || s.history.size() % kStateDim)
    throw_internal("sample " + s.sequence + ": action/history sizes are not whole vectors");
}

// Applies fn to every kept history step (masked steps stay exactly 0).
template <class F>
void each_kept_step(Sample& s, F fn) {
  for (size_t k = 0; k < s.history_keep.size(); ++k)
    if (s.history_keep[k]) fn(s.history.data() + k * kStateDim);
}

}  // namespace

void normalize_sample(Sample& s, const NormStats& stats) {
  if (s.normalized) throw_internal("sample " + s.sequence + " is normalised twice");
  check_sizes(s, stats);
  normalize(stats.state, s.state.data(), 1);
  each_kept_step(s, [&](float* v) { normalize(stats.state, v, 1); });
  normalize(stats.action, s.actions.data(), static_cast<int64_t>(s.actions.size() / kActionDim));
  s.normalized = true;
}

void denormalize_sample(Sample& s, const NormStats& stats) {
  if (!s.normalized) throw_internal("sample " + s.sequence + " is not normalised");
  check_sizes(s, stats);
  denormalize(stats.state, s.state.data(), 1);
  each_kept_step(s, [&](float* v) { denormalize(stats.state, v, 1); });
  denormalize(stats.action, s.actions.data(), static_cast<int64_t>(s.actions.size() / kActionDim));
  s.normalized = false;
}

std::vector<Transform> make_pipeline(const TransformOptions& options, std::shared_ptr<const NormStats> stats) {
  std::vector<Transform> p;
  if (options.image_width > 0 && options.image_height > 0)
    p.push_back({"resize", [options](Sample& s, Rng&) { resize_images(s, options.image_width, options.image_height); }});
  if (options.blur_sigma > 0) p.push_back({"img-blur", [options](Sample& s, Rng&) { blur_images(s, options.blur_sigma); }});
  if (options.no_cam) p.push_back({"no-cam", [](Sample& s, Rng&) { drop_cameras(s); }});
  if (options.history_step_dropout > 0)
    p.push_back({"history-step-dropout", [options](Sample& s, Rng& r) { drop_history_steps(s, options.history_step_dropout, r); }});
  if (options.history_full_dropout > 0)
    p.push_back({"history-dropout", [options](Sample& s, Rng& r) { drop_history(s, options.history_full_dropout, r); }});
  if (options.no_state_hist) p.push_back({"no-state-hist", [](Sample& s, Rng&) { mask_history(s); }});
  if (options.normalize) {
    if (!stats) throw_bad_input("transforms: normalisation requested but no statistics were loaded");
    p.push_back({"normalize", [stats](Sample& s, Rng&) { normalize_sample(s, *stats); }});
  }
  return p;
}

void run_pipeline(const std::vector<Transform>& pipeline, Sample& sample, Rng& rng) {
  for (const auto& t : pipeline) t.apply(sample, rng);
}

}  // namespace sensvla::data

// Drawing of the qualitative pictures (qualitative.h): the sample picture
// (caption, BEV panel, camera panels) and the sequence traces. Pure
// functions of a scene; qualitative_session.cpp runs the model.
#include "eval/qualitative.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/format.h"

namespace sensvla::eval {
namespace {

constexpr int kMargin = 16;
constexpr int kCaptionScale = 2;
constexpr int kLinePitch = 22;  // caption line height at scale 2 (14 px glyphs + spacing)
constexpr viz::Color kGridColor{52, 56, 66}, kAxisColor{96, 100, 112}, kPanelText{40, 40, 40};

// Schematic outline of a mid-size loader, base_link metres (the simulator's
// MachineParams: rear_overhang 3.2, front_reach 2.6, body_width 2.6,
// bucket_width 2.8): the rear body behind the joint, the front body ahead
// of it turned by the articulation angle, the bucket in front of that.
constexpr double kRearOverhang = 3.2, kFrontReach = 2.6, kBodyHalfWidth = 1.3;
constexpr double kBucketDepth = 1.0, kBucketHalfWidth = 1.4;

// `s` shortened with "..." to at most `width` pixels at `scale`.
std::string fit_text(const std::string& s, int width, int scale) {
  if (viz::text_width(s, scale) <= width) return s;
  std::string out = s;
  while (!out.empty() && viz::text_width(out + "...", scale) > width) out.pop_back();
  return out + "...";
}

// Nearest-neighbour enlargement by a whole factor: every source pixel
// becomes a factor x factor block of the same colour.
io::RgbImage enlarge(const io::RgbImage& in, int factor) {
  io::RgbImage out{in.width * factor, in.height * factor, {}};
  out.pixels.resize(static_cast<size_t>(out.width) * out.height * 3);
  for (int y = 0; y < out.height; ++y)
    for (int x = 0; x < out.width; ++x)
      std::copy_n(&in.pixels[(static_cast<size_t>(y / factor) * in.width + x / factor) * 3], 3,
                  &out.pixels[(static_cast<size_t>(y) * out.width + x) * 3]);
  return out;
}

// A base_link ground point (z = 0) in panel pixel coordinates for vector
// drawing: the pixel (floor(u), floor(v)) a point covers has its centre at
// (floor(u) + 0.5, ...), and the canvas rounds to the nearest pixel index.
struct PanelMap {
  const BevStyle& style;
  data::Pose base_to_lidar;
  std::array<double, 2> from_base(double x, double y) const {
    const data::Vec3 p = base_to_lidar.apply({x, y, 0});
    const BevPoint b = bev_point(style, p[0], p[1]);
    return {b.u - 0.5, b.v - 0.5};
  }
};

void draw_grid(viz::Canvas& c, const BevStyle& s) {
  for (double x = std::ceil(s.x_min / s.grid_m) * s.grid_m; x <= s.x_max; x += s.grid_m) {
    const double v = bev_point(s, x, 0).v - 0.5;
    c.line(0, v, c.width() - 1, v, std::abs(x) < 1e-9 ? kAxisColor : kGridColor);
  }
  for (double y = std::ceil(s.y_min / s.grid_m) * s.grid_m; y <= s.y_max; y += s.grid_m) {
    const double u = bev_point(s, 0, y).u - 0.5;
    c.line(u, 0, u, c.height() - 1, std::abs(y) < 1e-9 ? kAxisColor : kGridColor);
  }
}

// Points in range and below the cut, lowest first so higher points end on top.
int draw_points(viz::Canvas& c, const SampleScene& scene, const BevStyle& s) {
  struct Dot {
    double h;
    int col, row;
  };
  std::vector<Dot> dots;
  const size_t n = scene.points.size() / 5;
  dots.reserve(n);
  for (size_t i = 0; i < n; ++i) {
    const float* p = &scene.points[i * 5];
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) continue;
    const double h = scene.lidar_in_base.apply({p[0], p[1], p[2]})[2];
    if (h > s.height_cut) continue;
    const BevPoint b = bev_point(s, p[0], p[1]);
    const int col = static_cast<int>(std::floor(b.u)), row = static_cast<int>(std::floor(b.v));
    if (col < 0 || row < 0 || col >= c.width() || row >= c.height()) continue;
    dots.push_back({h, col, row});
  }
  std::stable_sort(dots.begin(), dots.end(), [](const Dot& a, const Dot& b) { return a.h < b.h; });
  for (const auto& d : dots) c.set(d.col, d.row, height_color(d.h, s));
  return static_cast<int>(dots.size());
}

void draw_machine(viz::Canvas& c, const PanelMap& m, double articulation) {
  auto poly = [&](const std::vector<std::array<double, 2>>& pts, double yaw) {
    const double cy = std::cos(yaw), sy = std::sin(yaw);
    std::vector<double> us, vs;
    for (size_t i = 0; i <= pts.size(); ++i) {
      const auto& p = pts[i % pts.size()];
      const auto q = m.from_base(cy * p[0] - sy * p[1], sy * p[0] + cy * p[1]);
      us.push_back(q[0]);
      vs.push_back(q[1]);
    }
    c.polyline(us, vs, kMachineColor, 1);
  };
  const double w = kBodyHalfWidth, b = kBucketHalfWidth;
  poly({{-kRearOverhang, -w}, {0, -w}, {0, w}, {-kRearOverhang, w}}, 0);
  poly({{0, -w}, {kFrontReach, -w}, {kFrontReach, w}, {0, w}}, articulation);
  poly({{kFrontReach, -b}, {kFrontReach + kBucketDepth, -b}, {kFrontReach + kBucketDepth, b}, {kFrontReach, b}},
       articulation);
  const auto joint = m.from_base(0, 0);
  c.disc(joint[0], joint[1], 1.5, kMachineColor);
}

void draw_path(viz::Canvas& c, const PanelMap& m, const std::vector<float>& chunk, viz::Color color, int thickness,
               double dot) {
  std::vector<double> us, vs;
  for (const auto& p : ego_path(chunk)) {
    const auto q = m.from_base(p[0], p[1]);
    us.push_back(q[0]);
    vs.push_back(q[1]);
  }
  c.polyline(us, vs, color, thickness);
  for (size_t k = 1; k < us.size(); ++k) c.disc(us[k], vs[k], dot, color);
}

// A bar of a round length (1, 2, 5, 10 or 20 m, at most 40 % of the panel
// width) in the panel's lower-left corner.
void draw_scale_bar(viz::Canvas& c, const BevStyle& s) {
  double metres = 1;
  for (double m : {2.0, 5.0, 10.0, 20.0})
    if (m <= 0.4 * (s.y_max - s.y_min)) metres = m;
  const int len = static_cast<int>(std::lround(metres * s.pixels_per_metre));
  const int x0 = 10, y0 = c.height() - 14;
  const std::string label = format_number("%.0f M", metres);
  // On its own dark patch, so the label stays readable over dense points.
  c.fill_rect(x0 - 5, y0 - 18, x0 + std::max(len, viz::text_width(label)) + 4, y0 + 7, kBevBackground);
  c.fill_rect(x0, y0, x0 + len - 1, y0 + 2, viz::colors::kWhite);
  c.fill_rect(x0, y0 - 4, x0, y0 + 2, viz::colors::kWhite);
  c.fill_rect(x0 + len - 1, y0 - 4, x0 + len - 1, y0 + 2, viz::colors::kWhite);
  c.text(x0, y0 - 13, label, viz::colors::kWhite);
}

viz::Canvas draw_bev(const SampleScene& scene, const BevStyle& s, int* points_drawn) {
  const int bw = static_cast<int>(std::lround((s.y_max - s.y_min) * s.pixels_per_metre));
  const int bh = static_cast<int>(std::lround((s.x_max - s.x_min) * s.pixels_per_metre));
  viz::Canvas bev(bw, bh, kBevBackground);
  draw_grid(bev, s);
  *points_drawn = draw_points(bev, scene, s);
  const PanelMap map{s, data::inverse(scene.lidar_in_base)};
  draw_machine(bev, map, scene.articulation);
  if (!scene.truth.empty()) draw_path(bev, map, scene.truth, kTruthColor, 4, 3);
  if (!scene.predicted.empty()) draw_path(bev, map, scene.predicted, kPredictedColor, 2, 2);
  draw_scale_bar(bev, s);
  return bev;
}

// Metre labels every second grid line: x to the left of the panel, y below it.
void draw_bev_ticks(viz::Canvas& c, const BevStyle& s, int x0, int y0, int bh) {
  const double step = 2 * s.grid_m;
  for (double x = std::ceil(s.x_min / step) * step; x <= s.x_max; x += step) {
    const std::string t = format_number("%.0f", x);
    const int v = y0 + static_cast<int>(std::floor(bev_point(s, x, 0).v));
    c.text(x0 - 4 - viz::text_width(t), v - 3, t, kPanelText);
  }
  for (double y = std::ceil(s.y_min / step) * step; y <= s.y_max; y += step) {
    const std::string t = format_number("%.0f", y);
    const int u = x0 + static_cast<int>(std::floor(bev_point(s, 0, y).u));
    c.text(u - viz::text_width(t) / 2, y0 + bh + 4, t, kPanelText);
  }
}

// The height ramp as a labelled bar, `width` pixels wide at (x, y).
void draw_height_legend(viz::Canvas& c, const BevStyle& s, int x, int y, int width) {
  const std::string title = "HEIGHT ABOVE GROUND:";
  x += c.text(x, y + 2, title, kPanelText) + 8;
  const int bar = width - viz::text_width(title) - 8;
  for (int i = 0; i < bar; ++i)
    c.fill_rect(x + i, y, x + i, y + 10, height_color(s.height_lo + (s.height_hi - s.height_lo) * i / (bar - 1), s));
  c.text(x, y + 14, format_number("%.0f M", s.height_lo), kPanelText);
  const std::string hi = format_number("%.0f M", s.height_hi);
  c.text(x + bar - viz::text_width(hi), y + 14, hi, kPanelText);
}

void draw_caption(viz::Canvas& c, const SampleScene& scene) {
  const int width = c.width() - 2 * kMargin;
  int y = kMargin;
  std::string head = scene.sequence + "   T = " + format_number("%.2f S", scene.t_s);
  if (!scene.model.empty()) head += "   MODEL: " + scene.model;
  c.text(kMargin, y, fit_text(head, width, kCaptionScale), viz::colors::kBlack, kCaptionScale);
  y += kLinePitch;
  c.text(kMargin, y,
         fit_text("TASK: " + (scene.prompt.empty() ? std::string("(NONE)") : scene.prompt), width, kCaptionScale),
         viz::colors::kBlack, kCaptionScale);
  y += kLinePitch;
  int x = kMargin;
  auto legend = [&](viz::Color color, const std::string& label) {
    c.fill_rect(x, y + 5, x + 23, y + 8, color);
    x += 30;
    x += c.text(x, y, label, viz::colors::kBlack, kCaptionScale) + 24;
  };
  legend(kTruthColor, "GROUND TRUTH 2 S PATH");
  if (!scene.predicted.empty()) {
    const PathErrors e = path_errors(scene.truth, scene.predicted);
    legend(kPredictedColor, "PREDICTED (FDE " + format_number("%.2f", e.fde) + " M, ADE " + format_number("%.2f", e.ade) + " M)");
  }
  y += kLinePitch;
  c.text(kMargin, y, fit_text("SAMPLE " + scene.sample_id, width, 1), kPanelText);
}

int caption_height() { return kMargin + 3 * kLinePitch + 22; }

// Panel sizes of the two views: each enlarged by the largest whole factor
// that fits half the BEV height (at least 1).
int view_factor(const io::RgbImage& v, int target_height) {
  return v.pixels.empty() ? 0 : std::max(1, target_height / std::max(1, v.height));
}

void draw_view(viz::Canvas& c, const io::RgbImage& v, int factor, int x, int y, const char* name, int empty_w,
               int empty_h) {
  if (factor == 0) {
    c.fill_rect(x, y + 14, x + empty_w - 1, y + 14 + empty_h - 1, viz::colors::kLightGrey);
    c.text(x + 8, y + 22, std::string("NO ") + name + " VIEW", kPanelText);
    c.text(x, y, std::string(name) + " CAMERA", kPanelText);
    return;
  }
  c.text(x, y,
         std::string(name) + " CAMERA  " + std::to_string(v.width) + "X" + std::to_string(v.height) +
             (factor > 1 ? "  SHOWN X" + std::to_string(factor) : std::string()),
         kPanelText);
  c.blit(factor > 1 ? enlarge(v, factor) : v, x, y + 14);
}

}  // namespace

const std::array<viz::Color, 5> kHeightRamp = {viz::Color{40, 60, 200}, viz::Color{70, 140, 240},
                                               viz::Color{150, 210, 240}, viz::Color{240, 240, 240},
                                               viz::Color{250, 200, 40}};

BevStyle bev_style_for(const LidarConfig& lidar) {
  BevStyle s;
  s.x_min = lidar.x_min, s.x_max = lidar.x_max, s.y_min = lidar.y_min, s.y_max = lidar.y_max;
  s.pixels_per_metre = std::clamp(std::floor(560.0 / (s.x_max - s.x_min)), 4.0, 20.0);
  return s;
}

viz::Color height_color(double height, const BevStyle& s) {
  const double t = std::clamp((height - s.height_lo) / (s.height_hi - s.height_lo), 0.0, 1.0) * 4;
  const int i = std::min(3, static_cast<int>(t));
  const double f = t - i;
  const viz::Color a = kHeightRamp[static_cast<size_t>(i)], b = kHeightRamp[static_cast<size_t>(i + 1)];
  auto mix = [f](uint8_t p, uint8_t q) { return static_cast<uint8_t>(std::lround(p + f * (q - p))); };
  return {mix(a.r, b.r), mix(a.g, b.g), mix(a.b, b.b)};
}

BevPoint bev_point(const BevStyle& s, double x, double y) {
  return {(s.y_max - y) * s.pixels_per_metre, (s.x_max - x) * s.pixels_per_metre};
}

std::vector<std::array<double, 2>> ego_path(const std::vector<float>& chunk) {
  if (chunk.size() % kActionDim != 0)
    throw_internal("ego_path: " + std::to_string(chunk.size()) + " values, expected A x 6");
  std::vector<std::array<double, 2>> path{{0, 0}};
  for (size_t k = 0; k < chunk.size() / kActionDim; ++k) {
    const auto& last = path.back();
    path.push_back({last[0] + chunk[k * kActionDim + 2], last[1] + chunk[k * kActionDim + 3]});
  }
  return path;
}

PathErrors path_errors(const std::vector<float>& truth, const std::vector<float>& predicted) {
  if (truth.size() != predicted.size() || truth.empty())
    throw_internal("path_errors: chunks of " + std::to_string(truth.size()) + " and " +
                   std::to_string(predicted.size()) + " values");
  const auto t = ego_path(truth), p = ego_path(predicted);
  PathErrors e;
  for (size_t k = 1; k < t.size(); ++k) e.ade += std::hypot(p[k][0] - t[k][0], p[k][1] - t[k][1]);
  e.ade /= static_cast<double>(t.size() - 1);
  e.fde = std::hypot(p.back()[0] - t.back()[0], p.back()[1] - t.back()[1]);
  return e;
}

BevStyle detail_style(const SampleScene& scene, const BevStyle& full, int width, int height) {
  const data::Pose to_lidar = data::inverse(scene.lidar_in_base);
  double x0 = 1e9, x1 = -1e9, y0 = 1e9, y1 = -1e9;
  auto cover = [&](double bx, double by) {
    const data::Vec3 p = to_lidar.apply({bx, by, 0});
    x0 = std::min(x0, p[0]), x1 = std::max(x1, p[0]), y0 = std::min(y0, p[1]), y1 = std::max(y1, p[1]);
  };
  for (double bx : {-kRearOverhang, kFrontReach + kBucketDepth})
    for (double by : {-kBucketHalfWidth, kBucketHalfWidth}) cover(bx, by);
  for (const auto* chunk : {&scene.truth, &scene.predicted})
    if (!chunk->empty())
      for (const auto& p : ego_path(*chunk)) cover(p[0], p[1]);
  constexpr double kPad = 2.0;
  BevStyle d = full;
  d.pixels_per_metre = std::clamp(std::floor(std::min(width / (y1 - y0 + 2 * kPad), height / (x1 - x0 + 2 * kPad))),
                                  full.pixels_per_metre, 40.0);
  const double cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
  const double hx = height / d.pixels_per_metre / 2, hy = width / d.pixels_per_metre / 2;
  d.x_min = cx - hx, d.x_max = cx + hx, d.y_min = cy - hy, d.y_max = cy + hy;
  d.grid_m = d.pixels_per_metre >= 20 ? 1 : 2;
  return d;
}

viz::Canvas render_sample(const SampleScene& scene, const BevStyle& style, SampleLayout* layout) {
  if (!(style.x_max > style.x_min) || !(style.y_max > style.y_min) || !(style.pixels_per_metre > 0) ||
      !(style.height_hi > style.height_lo))
    throw_internal("render_sample: empty BEV area or height range");
  constexpr int kTitle = 14, kGap = 40;  // panel title height; gap between panels (room for tick labels)
  SampleLayout l;
  int detail_points = 0;
  const viz::Canvas bev = draw_bev(scene, style, &l.points_drawn);
  l.bev_x = kMargin + 28, l.bev_y = caption_height() + kTitle, l.bev_width = bev.width(), l.bev_height = bev.height();
  l.detail = detail_style(scene, style, kDetailWidth, l.bev_height);
  const viz::Canvas detail = draw_bev(scene, l.detail, &detail_points);
  l.detail_x = l.bev_x + l.bev_width + kGap, l.detail_y = l.bev_y;
  const int target = (l.bev_height - 2 * kTitle - 12) / 2;
  int views_w = 0;
  for (int i = 0; i < 2; ++i) {
    l.view_scale[i] = view_factor(scene.views[i], target);
    views_w = std::max(views_w, l.view_scale[i] == 0 ? 4 * target / 3 : scene.views[i].width * l.view_scale[i]);
  }
  const int vx = l.detail_x + detail.width() + 24;
  l.view_x = {vx, vx};
  l.view_y[0] = l.bev_y;
  const int front_h = l.view_scale[0] == 0 ? target : scene.views[0].height * l.view_scale[0];
  l.view_y[1] = l.view_y[0] + front_h + 12 + kTitle;
  const int rear_h = l.view_scale[1] == 0 ? target : scene.views[1].height * l.view_scale[1];
  const int width = std::max(vx + std::max(views_w, 200) + kMargin, 760);
  const int legend_y = l.bev_y + l.bev_height + 34;
  const int height = std::max(legend_y + 24, l.view_y[1] + rear_h) + kMargin;

  viz::Canvas c(width, height, viz::colors::kWhite);
  draw_caption(c, scene);
  c.text(l.bev_x, l.bev_y - kTitle, fit_text("LIDAR, TOP DOWN", l.bev_width, 1), kPanelText);
  c.blit(bev.image(), l.bev_x, l.bev_y);
  draw_bev_ticks(c, style, l.bev_x, l.bev_y, l.bev_height);
  c.text(l.detail_x, l.detail_y - kTitle,
         fit_text("DETAIL, " + format_number("%.0f PX/M", l.detail.pixels_per_metre), detail.width(), 1), kPanelText);
  c.blit(detail.image(), l.detail_x, l.detail_y);
  draw_bev_ticks(c, l.detail, l.detail_x, l.detail_y, l.bev_height);
  c.text(l.bev_x, l.bev_y + l.bev_height + 16, "M IN LIDAR_FRONT AT T0: X FORWARD (UP), Y LEFT", kPanelText);
  draw_height_legend(c, style, l.bev_x, legend_y, std::min(l.detail_x + detail.width() - l.bev_x, 420));
  draw_view(c, scene.views[0], l.view_scale[0], l.view_x[0], l.view_y[0] - kTitle, "FRONT", 4 * target / 3, target);
  draw_view(c, scene.views[1], l.view_scale[1], l.view_x[1], l.view_y[1] - kTitle, "REAR", 4 * target / 3, target);
  if (layout != nullptr) *layout = l;
  return c;
}

viz::Canvas render_sequence(const SequenceTrace& trace, std::vector<viz::ChartFrame>* frames) {
  static const std::array<const char*, kActionDim> kUnits = {"M/S", "RAD", "M", "M", "RAD/S", "RAD/S"};
  constexpr int kChartW = 620, kChartH = 290, kGap = 12;
  const int caption_h = kMargin + 2 * kLinePitch + 4;
  viz::Canvas c(2 * kChartW + kGap + 2 * kMargin, caption_h + 3 * kChartH + 2 * kGap + kMargin, viz::colors::kWhite);
  c.text(kMargin, kMargin,
         trace.sequence + (trace.model.empty() ? std::string() : "   MODEL: " + trace.model) + "   " +
             std::to_string(trace.t_s.size()) + " SAMPLES",
         viz::colors::kBlack, kCaptionScale);
  c.text(kMargin, kMargin + kLinePitch,
         "HORIZON STEP " + std::to_string(trace.step) + " (T0 + " + format_number("%.2f", trace.step_s) +
             " S): TRUTH (GREEN) VS PREDICTED (RED)",
         viz::colors::kBlack, kCaptionScale);
  if (frames != nullptr) frames->clear();
  for (int d = 0; d < kActionDim; ++d) {
    viz::Series truth{"truth", trace.t_s, {}, kTruthColor, 2, false};
    viz::Series pred{"predicted", trace.t_s, {}, kPredictedColor, 2, false};
    double se = 0;
    for (size_t i = 0; i < trace.t_s.size(); ++i) {
      truth.y.push_back(trace.truth[i][static_cast<size_t>(d)]);
      if (i < trace.predicted.size()) {
        pred.y.push_back(trace.predicted[i][static_cast<size_t>(d)]);
        se += std::pow(pred.y.back() - truth.y.back(), 2);
      }
    }
    viz::Chart chart;
    chart.title = std::string(kActionNames[static_cast<size_t>(d)]) + " (" + kUnits[static_cast<size_t>(d)] + ")";
    if (!pred.y.empty()) chart.title += "   RMSE " + format_number("%.4g", std::sqrt(se / static_cast<double>(pred.y.size())));
    chart.x.label = "T (S) FROM SEQUENCE START";
    chart.y.label = kUnits[static_cast<size_t>(d)];
    chart.series.push_back(std::move(truth));
    if (!pred.y.empty()) chart.series.push_back(std::move(pred));
    const int x = kMargin + (d % 2) * (kChartW + kGap), y = caption_h + (d / 2) * (kChartH + kGap);
    const viz::ChartFrame f = viz::draw_chart(c, chart, x, y, kChartW, kChartH);
    if (frames != nullptr) frames->push_back(f);
  }
  return c;
}

}  // namespace sensvla::eval

// Sample -> Observation and the checkpoint/data agreement checks (observation.h).
#include "policy/observation.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "data/transforms.h"

namespace sensvla::policy {
namespace {

int view_side(const nlohmann::json& trainer, const char* key, const std::string& where) {
  if (!trainer.contains(key)) return 0;
  const auto& v = trainer.at(key);
  if (!v.is_number_integer() || v.get<int64_t>() < 0 || v.get<int64_t>() > 16384)
    throw_bad_input(where + ": trainer." + key + ": expected an integer in 0..16384, got " + v.dump());
  return v.get<int>();
}

RgbImage to_policy_image(const io::RgbImage& image) { return {image.height, image.width, image.pixels}; }

std::string component_difference(const ComponentStats& saved, const ComponentStats& data, const std::string& what) {
  if (saved.size() != data.size())
    return what + ": " + std::to_string(saved.size()) + " components in the checkpoint, " +
           std::to_string(data.size()) + " in the data";
  // Both sides come from the same double arithmetic when the data is the
  // training data, so anything beyond printing round-off is other data.
  auto close = [](double a, double b) { return std::abs(a - b) <= 1e-9 * std::max({1.0, std::abs(a), std::abs(b)}); };
  for (int i = 0; i < saved.size(); ++i) {
    const auto k = static_cast<size_t>(i);
    for (const char* field : {"mean", "std"}) {
      const double a = field[0] == 'm' ? saved.mean[k] : saved.std[k], b = field[0] == 'm' ? data.mean[k] : data.std[k];
      if (close(a, b)) continue;
      char buf[96];
      std::snprintf(buf, sizeof buf, ": checkpoint %.9g, data %.9g", a, b);
      return what + "." + saved.names[k] + "." + field + buf;
    }
  }
  return "";
}

}  // namespace

std::string norm_stats_difference(const NormStats& checkpoint, const NormStats& data) {
  std::string d = component_difference(checkpoint.action, data.action, "norm_stats.action");
  return d.empty() ? component_difference(checkpoint.state, data.state, "norm_stats.state") : d;
}

ViewSize training_view_size(const nlohmann::json& state_json, const std::string& where) {
  if (!state_json.is_object() || !state_json.contains("trainer") || !state_json.at("trainer").is_object()) return {};
  const auto& trainer = state_json.at("trainer");
  ViewSize size{view_side(trainer, "image_width", where), view_side(trainer, "image_height", where)};
  if ((size.width > 0) != (size.height > 0))
    throw_bad_input(where + ": trainer.image_width/image_height: " + std::to_string(size.width) + " x " +
                    std::to_string(size.height) + ", expected both set or both 0");
  return size;
}

void prepare_views(data::Sample& sample, const ViewSize& size) {
  if (size.resizes()) data::resize_images(sample, size.width, size.height);
}

Observation observation_from_sample(const data::Sample& s) {
  const std::string where = "sample " + s.sequence + " at t0 " + std::to_string(s.t0_ns);
  if (s.normalized) throw_bad_input(where + ": normalised sample, the Policy API expects physical units");
  if (s.history.size() % kStateDim != 0)
    throw_bad_input(where + ": history of " + std::to_string(s.history.size()) + " floats, expected L x 20");
  Observation o;
  if (s.cameras_present) {
    if (!s.cameras[0].pixels.empty()) o.front = to_policy_image(s.cameras[0]);
    if (!s.cameras[1].pixels.empty()) o.rear = to_policy_image(s.cameras[1]);
  }
  o.points = s.points;
  o.state = s.state;
  const size_t steps = s.history.size() / kStateDim;
  o.history.resize(steps);
  for (size_t k = 0; k < steps; ++k)
    std::copy_n(s.history.begin() + static_cast<std::ptrdiff_t>(k * kStateDim), kStateDim, o.history[k].begin());
  o.prompt = s.prompt;
  return o;
}

double command_rate_hz(const data::Recording& recording) {
  const auto& t = recording.command.stamps;
  if (t.size() < 2) return 0;
  std::vector<int64_t> periods;
  periods.reserve(t.size() - 1);
  for (size_t i = 1; i < t.size(); ++i) periods.push_back(t[i] - t[i - 1]);
  std::nth_element(periods.begin(), periods.begin() + static_cast<std::ptrdiff_t>(periods.size() / 2), periods.end());
  const int64_t median = periods[periods.size() / 2];
  return median > 0 ? 1e9 / static_cast<double>(median) : 0;
}

void check_control_rate(const data::Recording& recording, const DataConfig& config, const std::string& checkpoint) {
  const double hz = command_rate_hz(recording);
  if (hz > 0 && std::abs(hz - config.control_hz) <= 0.05 * config.control_hz) return;
  char buf[160];
  std::snprintf(buf, sizeof buf, ": /vehicle/command runs at %.2f Hz, but the checkpoint's data.control_hz is %.2f", hz,
                config.control_hz);
  throw_bad_input(recording.path + buf + " (" + checkpoint + ")");
}

}  // namespace sensvla::policy

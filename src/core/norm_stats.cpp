// Normalisation statistics JSON I/O and the z-score transforms (see
// norm_stats.h).
#include "core/norm_stats.h"

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"

namespace sensvla {

const std::array<const char*, kStateDim> kStateNames = {
    "vx",           "yaw_rate",     "imu_front_ax", "imu_front_ay", "imu_front_az", "imu_front_wx", "imu_front_wy",
    "imu_front_wz", "imu_rear_ax",  "imu_rear_ay",  "imu_rear_az",  "imu_rear_wx",  "imu_rear_wy",  "imu_rear_wz",
    "imu_cab_ax",   "imu_cab_ay",   "imu_cab_az",   "imu_cab_wx",   "imu_cab_wy",   "imu_cab_wz"};
const std::array<const char*, kActionDim> kActionNames = {"vx", "steer", "dx", "dy", "arm_rate", "bucket_rate"};

namespace {

std::vector<double> read_vector(const nlohmann::json& section, const std::string& key, size_t size,
                                const std::string& where) {
  auto it = section.find(key);
  if (it == section.end()) throw_bad_input(where + ": missing key '" + key + "'");
  if (!it->is_array() || it->size() != size)
    throw_bad_input(where + ": '" + key + "' must be an array of " + std::to_string(size) + " numbers, found " +
                    (it->is_array() ? std::to_string(it->size()) + " entries" : std::string(it->type_name())));
  std::vector<double> values;
  for (size_t i = 0; i < size; ++i) {
    const auto& v = (*it)[i];
    if (!v.is_number() || !std::isfinite(v.get<double>()))
      throw_bad_input(where + ": '" + key + "[" + std::to_string(i) + "]' must be a finite number, found " + v.dump());
    values.push_back(v.get<double>());
  }
  return values;
}

template <size_t N>
ComponentStats read_component(const nlohmann::json& j, const char* name, const std::array<const char*, N>& names,
                              const std::string& where) {
  const std::string at = where + ": " + name;
  auto it = j.find(name);
  if (it == j.end() || !it->is_object()) throw_bad_input(where + ": missing object '" + name + "'");
  const auto& s = *it;
  ComponentStats c;
  auto n = s.find("names");
  if (n == s.end() || !n->is_array() || n->size() != N)
    throw_bad_input(at + ".names must list the " + std::to_string(N) + " components in SPEC order");
  for (size_t i = 0; i < N; ++i) {
    if (!(*n)[i].is_string() || (*n)[i].get<std::string>() != names[i])
      throw_bad_input(at + ".names[" + std::to_string(i) + "]: expected '" + names[i] + "', found " + (*n)[i].dump());
    c.names.push_back(names[i]);
  }
  c.mean = read_vector(s, "mean", N, at);
  c.std = read_vector(s, "std", N, at);
  c.min = read_vector(s, "min", N, at);
  c.max = read_vector(s, "max", N, at);
  c.q01 = read_vector(s, "q01", N, at);
  c.q99 = read_vector(s, "q99", N, at);
  for (size_t i = 0; i < N; ++i) {
    if (c.std[i] < 0) throw_bad_input(at + ".std[" + std::to_string(i) + "] is negative");
    if (c.min[i] > c.max[i]) throw_bad_input(at + ": min > max for '" + names[i] + "'");
  }
  auto count = s.find("count");
  if (count == s.end() || !count->is_number_integer() || count->get<int64_t>() < 1)
    throw_bad_input(at + ".count must be a positive integer");
  c.count = count->get<int64_t>();
  return c;
}

nlohmann::json component_to_json(const ComponentStats& c) {
  return {{"names", c.names}, {"mean", c.mean}, {"std", c.std}, {"min", c.min},
          {"max", c.max},     {"q01", c.q01},   {"q99", c.q99}, {"count", c.count}};
}

}  // namespace

NormStats norm_stats_from_json(const nlohmann::json& j, const std::string& where) {
  if (!j.is_object()) throw_bad_input(where + ": normalisation statistics must be a JSON object");
  return {read_component(j, "state", kStateNames, where), read_component(j, "action", kActionNames, where)};
}

nlohmann::json norm_stats_to_json(const NormStats& stats) {
  return {{"state", component_to_json(stats.state)}, {"action", component_to_json(stats.action)}};
}

NormStats load_norm_stats(const std::string& path) {
  std::string text = read_file(path);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw_bad_input(path + ": not valid JSON at byte " + std::to_string(e.byte));
  }
  return norm_stats_from_json(j, path);
}

void save_norm_stats(const std::string& path, const NormStats& stats) {
  // Round-trip through the validator so a bad statistic fails at save time,
  // not when the checkpoint is loaded on the machine.
  auto j = norm_stats_to_json(stats);
  norm_stats_from_json(j, path);
  write_file_atomic(path, j.dump(2) + "\n");
}

void normalize(const ComponentStats& stats, float* values, int64_t count) {
  const int d = stats.size();
  for (int64_t r = 0; r < count; ++r)
    for (int i = 0; i < d; ++i) {
      float& v = values[r * d + i];
      v = static_cast<float>((v - stats.mean[i]) / std::max(stats.std[i], kMinStd));
    }
}

void denormalize(const ComponentStats& stats, float* values, int64_t count) {
  const int d = stats.size();
  for (int64_t r = 0; r < count; ++r)
    for (int i = 0; i < d; ++i) {
      float& v = values[r * d + i];
      v = static_cast<float>(v * std::max(stats.std[i], kMinStd) + stats.mean[i]);
    }
}

double agg_z(const std::array<double, kActionDim>& rmse_z) {
  double sum = 0;
  for (double r : rmse_z) sum += r;
  return sum / kActionDim;
}

double z_rmse(double physical_rmse, double std) { return physical_rmse / std::max(std, kMinStd); }

}  // namespace sensvla

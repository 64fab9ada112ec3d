// Normalisation statistics: the z-score parameters of every state and
// action component (SPEC §1), computed from the training split by the
// dataset tools and saved beside every checkpoint. Trainer, evaluator and
// runtime load them the same way; a missing, mis-sized or non-finite entry
// is an error naming the file and key. Torch-free.
//
// JSON layout (one document):
//   {"state":  {"names": [20], "mean": [20], "std": [20], "min": [20], "max": [20],
//               "q01": [20], "q99": [20], "count": n},
//    "action": {... the same with 6 components ...}}
// Component order is SPEC §1's: kStateNames, kActionNames.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

namespace sensvla {

constexpr int kStateDim = 20;
constexpr int kActionDim = 6;

extern const std::array<const char*, kStateDim> kStateNames;
extern const std::array<const char*, kActionDim> kActionNames;

struct ComponentStats {
  std::vector<std::string> names;
  std::vector<double> mean, std, min, max, q01, q99;
  int64_t count = 0;  // samples the statistics were computed from

  int size() const { return static_cast<int>(names.size()); }
};

struct NormStats {
  ComponentStats state;   // kStateDim components
  ComponentStats action;  // kActionDim components
};

// A std below this is treated as this (a component that never varies in
// the training split, e.g. a silent IMU axis, must not blow up z-scores).
constexpr double kMinStd = 1e-6;

// Parses and validates: sizes 20 and 6, names in SPEC order, finite values,
// std > 0, min <= max, count >= 1. `where` (a file name) starts every error.
NormStats norm_stats_from_json(const nlohmann::json& j, const std::string& where);
nlohmann::json norm_stats_to_json(const NormStats& stats);
NormStats load_norm_stats(const std::string& path);
void save_norm_stats(const std::string& path, const NormStats& stats);  // atomic

// Agg of SPEC §7, the one figure both the evaluation and the trainer's
// validation rank models by: the mean over the six action components of
// the z-space RMSE. The evaluation gets each component's z-space RMSE from
// its physical one (z_rmse), the trainer from normalised chunks directly.
double agg_z(const std::array<double, kActionDim>& rmse_z);
// A physical RMSE in z-space units: divided by max(std, kMinStd).
double z_rmse(double physical_rmse, double std);

// In place, element-wise over `count` vectors of size stats.size():
// z = (x - mean) / max(std, kMinStd) and its inverse.
void normalize(const ComponentStats& stats, float* values, int64_t count);
void denormalize(const ComponentStats& stats, float* values, int64_t count);

}  // namespace sensvla

// The diagnostics Markdown (eval/diagnostics.h) from hand-written
// metrics.json documents: the layer table lists each model's gates and
// shares, the phase table gives each model's Agg per phase with the
// second model's change and its no-bev Δ×, the summary sentence names the
// phases where the second model is lower, and documents without
// diagnostics render as a line saying so.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "eval/diagnostics.h"

namespace sensvla::eval {
namespace {

nlohmann::json metrics(double load, double drive, bool with_bev) {
  nlohmann::json m;
  m["ablations"]["full"]["groups"]["aggregate"] = {{"agg_z", (load + drive) / 2}, {"samples", 30}};
  m["diagnostics"]["phases"]["full"]["load"] = {{"agg_z", load}, {"samples", 10}};
  m["diagnostics"]["phases"]["full"]["drive"] = {{"agg_z", drive}, {"samples", 20}};
  m["diagnostics"]["layers"] = nlohmann::json::array({{{"layer", 1}, {"source", "vlm"}, {"gate", nullptr}, {"bev_attention_share", 0.0}}});
  if (with_bev) {
    m["diagnostics"]["phases"]["no-bev"]["load"] = {{"agg_z", 2 * load}, {"samples", 10}};
    m["diagnostics"]["layers"].push_back({{"layer", 2}, {"source", "bev"}, {"gate", 0.25}, {"bev_attention_share", 1.0}});
  }
  return m;
}

TEST(DiagnosticsReport, TwoModelsSideBySide) {
  const auto base = metrics(1.0, 1.0, false), ours = metrics(0.8, 1.2, true);
  const std::vector<ModelMetrics> models = {{"baseline", "b.json", &base}, {"sensvla", "s.json", &ours}};
  const std::string layers = layer_diagnostics_markdown(models);
  EXPECT_NE(layers.find("| sensvla | 2 | bev | 0.2500 | 1.000 |"), std::string::npos) << layers;
  EXPECT_NE(layers.find("| baseline | 1 | vlm | – | 0.000 |"), std::string::npos) << layers;
  const std::string phases = phase_diagnostics_markdown(models);
  EXPECT_NE(phases.find("| loading | load | 10 | 1.000 | 0.800 | -20.0 % | 1.600 | 2.00 |"), std::string::npos) << phases;
  EXPECT_NE(phases.find("| driving | drive | 20 | 1.000 | 1.200 | +20.0 % | – | – |"), std::string::npos) << phases;
  EXPECT_NE(phases.find("| **all** | 30 |"), std::string::npos) << phases;
  EXPECT_LT(phases.find("| load |"), phases.find("| drive |"));  // cycle order, not alphabetical
  const std::string all = diagnostics_markdown(models);
  EXPECT_NE(all.find("sensvla has the lower Agg in: load; not lower in: drive"), std::string::npos) << all;
}

TEST(DiagnosticsReport, OlderMetricsWithoutDiagnostics) {
  const nlohmann::json old = {{"ablations", {{"full", {{"groups", {{"aggregate", {{"agg_z", 1.0}, {"samples", 3}}}}}}}}}};
  const std::vector<ModelMetrics> models = {{"old", "old.json", &old}};
  EXPECT_NE(layer_diagnostics_markdown(models).find("No layer diagnostics"), std::string::npos);
  EXPECT_NE(phase_diagnostics_markdown(models).find("No per-phase errors"), std::string::npos);
}

}  // namespace
}  // namespace sensvla::eval

// The evaluation's diagnostics as Markdown, from metrics.json documents
// (their "diagnostics" object, written by the evaluator): the expert's BEV
// gates tanh(g) and the share of cross-attention mass on BEV tokens per
// layer, and the errors by operator phase (phase.h) side by side for
// several models, so a report can say in which phases the lidar pathway
// lowers the error and in which it does not. A document without
// diagnostics (written before they existed) renders as a line saying so.
// Torch-free.
#pragma once

#include <string>
#include <vector>

#include "eval/report.h"

namespace sensvla::eval {

// Per model with diagnostics.layers: | layer | source | gate tanh(g) | BEV attention share |.
std::string layer_diagnostics_markdown(const std::vector<ModelMetrics>& models);
// Agg (z-space) per phase group for `full`, each later model's change
// against the first, and no-bev's Agg and Δ× per phase where a model has
// it; a last row "all" from the aggregate group.
std::string phase_diagnostics_markdown(const std::vector<ModelMetrics>& models);
// Both tables with their headings (level-2 "Diagnostics") and a sentence
// listing the phases where the last model is better than the first.
std::string diagnostics_markdown(const std::vector<ModelMetrics>& models);

}  // namespace sensvla::eval

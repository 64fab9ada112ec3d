// Tables of the evaluation (SPEC §7, the paper's Table I and II) as
// Markdown and CSV, from metrics.json documents, for one model or several
// side by side (`sensvla compare`), and the demo's report.md from its
// demo.json. Rendering reads the JSON, not the C++ structs, so a report can
// be rebuilt from files alone; a missing key is a BadInput error naming the
// file and the key path. Torch-free.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

namespace sensvla::eval {

struct ModelMetrics {
  std::string name;           // column/row label ("sensvla", "baseline", a directory name)
  std::string source;         // file it came from, for error messages
  const nlohmann::json* metrics = nullptr;  // a metrics.json document
};

// The ablations in the paper's order, then any others alphabetically.
std::vector<std::string> ablation_order(const nlohmann::json& metrics);

// Table I: per-component physical RMSE, dx+dy, FDE and ADE by task group,
// for the `full` ablation; with several models, a row per (group, model)
// and, for each later model, its relative change against the first
// ("-28.1 %").
std::string table1_markdown(const std::vector<ModelMetrics>& models, const std::string& ablation = "full");
// Table II: Agg (z-space) and Δ× of every ablation, a column pair per model.
std::string table2_markdown(const std::vector<ModelMetrics>& models);
// Per-horizon-step RMSE of one model and ablation, one row per step.
std::string per_step_markdown(const ModelMetrics& model, const std::string& ablation = "full");

std::string table1_csv(const ModelMetrics& model);    // ablation,group,component,rmse + fde/ade rows
std::string table2_csv(const ModelMetrics& model);    // ablation,agg_z,delta_x
std::string per_step_csv(const ModelMetrics& model);  // ablation,group,step,component,rmse

// "-28.1 %" for (value - reference) / reference; "n/a" when reference is 0.
std::string relative_change(double value, double reference);

// The demo's report.md (pipeline/demo.h) from its demo.json document as it
// stands before the report stage: the paper's findings, Table I and II of
// doc.eval.{baseline,sensvla}, the pictures, the data and its discard
// report, BEV pretraining, training and the time per stage so far.
// `source` names the document in errors.
std::string demo_report_markdown(const nlohmann::json& demo, const std::string& source = "demo.json");

}  // namespace sensvla::eval

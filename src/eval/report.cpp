// Markdown and CSV tables of evaluation metrics (see report.h).
#include "eval/report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "eval/metrics.h"

namespace sensvla::eval {
namespace {

const char* const kPaperAblations[] = {"full", "img-blur", "no-state-hist", "no-bev", "no-cam"};
const char* const kGroups[] = {"aggregate", "loading", "driving"};

// j[keys[0]][keys[1]]... with an error naming the file and path.
const nlohmann::json& at(const ModelMetrics& m, std::initializer_list<std::string> keys) {
  const nlohmann::json* j = m.metrics;
  std::string path;
  for (const auto& k : keys) {
    path += (path.empty() ? "" : ".") + k;
    if (!j->is_object() || !j->contains(k)) throw_bad_input(m.source + ": missing key '" + path + "'");
    j = &(*j)[k];
  }
  return *j;
}

double number(const ModelMetrics& m, std::initializer_list<std::string> keys) {
  const auto& j = at(m, keys);
  if (!j.is_number()) throw_bad_input(m.source + ": expected a number at '" + *(keys.end() - 1) + "'");
  return j.get<double>();
}

bool has_group(const ModelMetrics& m, const std::string& ablation, const std::string& group) {
  const auto& a = at(m, {"ablations"});
  return a.contains(ablation) && a[ablation].contains("groups") && a[ablation]["groups"].contains(group);
}

std::string fmt(double v, int decimals = 3) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

std::vector<std::string> table1_columns() {
  std::vector<std::string> c(kComponentKeys.begin(), kComponentKeys.end());
  c.push_back(kDisplacementKey);
  return c;
}

}  // namespace

std::string relative_change(double value, double reference) {
  if (reference == 0 || !std::isfinite(reference)) return "n/a";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%+.1f %%", 100.0 * (value - reference) / reference);
  return buf;
}

std::vector<std::string> ablation_order(const nlohmann::json& metrics) {
  std::vector<std::string> out;
  if (!metrics.contains("ablations")) return out;
  const auto& a = metrics["ablations"];
  for (const char* name : kPaperAblations)
    if (a.contains(name)) out.push_back(name);
  for (const auto& [name, value] : a.items())
    if (std::find(out.begin(), out.end(), name) == out.end()) out.push_back(name);
  return out;
}

std::string table1_markdown(const std::vector<ModelMetrics>& models, const std::string& ablation) {
  std::ostringstream s;
  const auto columns = table1_columns();
  s << "| group | model |";
  for (const auto& c : columns) s << " " << c << " |";
  s << " FDE | ADE | samples |\n|---|---|";
  for (size_t i = 0; i < columns.size() + 3; ++i) s << "---:|";
  s << "\n";
  for (const char* group : kGroups) {
    if (models.empty() || !has_group(models[0], ablation, group)) continue;
    for (size_t mi = 0; mi < models.size(); ++mi) {
      const auto& m = models[mi];
      if (!has_group(m, ablation, group)) continue;
      s << "| " << group << " | " << m.name << " |";
      for (const auto& c : columns) s << " " << fmt(number(m, {"ablations", ablation, "groups", group, "rmse", c})) << " |";
      s << " " << fmt(number(m, {"ablations", ablation, "groups", group, "fde"})) << " | "
        << fmt(number(m, {"ablations", ablation, "groups", group, "ade"})) << " | "
        << int64_t(number(m, {"ablations", ablation, "groups", group, "samples"})) << " |\n";
      if (mi == 0) continue;
      // Relative change of this model against the first.
      const auto& r = models[0];
      s << "| " << group << " | Δ vs " << r.name << " |";
      for (const auto& c : columns)
        s << " " << relative_change(number(m, {"ablations", ablation, "groups", group, "rmse", c}),
                                    number(r, {"ablations", ablation, "groups", group, "rmse", c}))
          << " |";
      for (const char* k : {"fde", "ade"})
        s << " " << relative_change(number(m, {"ablations", ablation, "groups", group, k}),
                                    number(r, {"ablations", ablation, "groups", group, k}))
          << " |";
      s << " |\n";
    }
  }
  return s.str();
}

std::string table2_markdown(const std::vector<ModelMetrics>& models) {
  std::ostringstream s;
  s << "| ablation |";
  for (const auto& m : models) s << " " << m.name << " Agg | " << m.name << " Δ× |";
  s << "\n|---|";
  for (size_t i = 0; i < models.size(); ++i) s << "---:|---:|";
  s << "\n";
  if (models.empty()) return s.str();
  // Every ablation any model has, in the paper's order (the baseline has no no-bev).
  nlohmann::json all = {{"ablations", nlohmann::json::object()}};
  for (const auto& m : models)
    for (const auto& name : ablation_order(*m.metrics)) all["ablations"][name] = true;
  for (const auto& ablation : ablation_order(all)) {
    s << "| " << ablation << " |";
    for (const auto& m : models) {
      if (!at(m, {"ablations"}).contains(ablation)) {
        s << " – | – |";
        continue;
      }
      s << " " << fmt(number(m, {"ablations", ablation, "agg_z"})) << " | "
        << fmt(number(m, {"ablations", ablation, "delta_x"}), 2) << " |";
    }
    s << "\n";
  }
  return s.str();
}

std::string per_step_markdown(const ModelMetrics& m, const std::string& ablation) {
  std::ostringstream s;
  const auto columns = table1_columns();
  s << "| step | t (s) |";
  for (const auto& c : columns) s << " " << c << " |";
  s << "\n|---:|---:|";
  for (size_t i = 0; i < columns.size(); ++i) s << "---:|";
  s << "\n";
  const auto& steps = at(m, {"ablations", ablation, "groups", "aggregate", "rmse_per_step"});
  for (size_t k = 0; k < steps.size(); ++k) {
    s << "| " << k << " | " << fmt(0.2 * double(k + 1), 1) << " |";
    for (const auto& c : columns) s << " " << fmt(steps[k].at(c).get<double>()) << " |";
    s << "\n";
  }
  return s.str();
}

std::string table1_csv(const ModelMetrics& m) {
  std::ostringstream s;
  s << "ablation,group,metric,value\n";
  for (const auto& ablation : ablation_order(*m.metrics))
    for (const auto& [group, g] : at(m, {"ablations", ablation, "groups"}).items()) {
      for (const auto& c : table1_columns())
        s << ablation << "," << group << ",rmse_" << c << "," << g.at("rmse").at(c).get<double>() << "\n";
      s << ablation << "," << group << ",fde," << g.at("fde").get<double>() << "\n";
      s << ablation << "," << group << ",ade," << g.at("ade").get<double>() << "\n";
      s << ablation << "," << group << ",samples," << g.at("samples").get<int64_t>() << "\n";
    }
  return s.str();
}

std::string table2_csv(const ModelMetrics& m) {
  std::ostringstream s;
  s << "ablation,agg_z,delta_x\n";
  for (const auto& ablation : ablation_order(*m.metrics))
    s << ablation << "," << number(m, {"ablations", ablation, "agg_z"}) << ","
      << number(m, {"ablations", ablation, "delta_x"}) << "\n";
  return s.str();
}

std::string per_step_csv(const ModelMetrics& m) {
  std::ostringstream s;
  s << "ablation,group,step,component,rmse\n";
  for (const auto& ablation : ablation_order(*m.metrics))
    for (const auto& [group, g] : at(m, {"ablations", ablation, "groups"}).items()) {
      const auto& steps = g.at("rmse_per_step");
      for (size_t k = 0; k < steps.size(); ++k)
        for (const auto& c : table1_columns())
          s << ablation << "," << group << "," << k << "," << c << "," << steps[k].at(c).get<double>() << "\n";
    }
  return s.str();
}

}  // namespace sensvla::eval

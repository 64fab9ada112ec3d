// Diagnostics tables (see diagnostics.h).
#include "eval/diagnostics.h"

#include <cmath>
#include <sstream>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/format.h"
#include "eval/phase.h"

namespace sensvla::eval {
namespace {

const nlohmann::json* diagnostics(const ModelMetrics& m, const char* key) {
  if (!m.metrics->contains("diagnostics")) return nullptr;
  const auto& d = (*m.metrics)["diagnostics"];
  if (!d.is_object()) throw_bad_input(m.source + ": 'diagnostics' must be an object");
  return d.contains(key) ? &d[key] : nullptr;
}

std::string figure(const nlohmann::json& v, int decimals = 3) {
  return v.is_number() ? format_fixed(v.get<double>(), decimals) : "–";
}

// The phase groups present in any model, in cycle order, "unknown" last.
std::vector<std::string> phases_present(const std::vector<ModelMetrics>& models) {
  std::vector<std::string> all = phase_groups(), out;
  all.push_back(kUnknownPhase);
  for (const auto& p : all)
    for (const auto& m : models)
      if (const auto* ph = diagnostics(m, "phases"); ph && ph->contains("full") && (*ph)["full"].contains(p)) {
        out.push_back(p);
        break;
      }
  return out;
}

// agg_z of `ablation` in phase p ("all": the aggregate group); null when absent.
nlohmann::json phase_agg(const ModelMetrics& m, const std::string& ablation, const std::string& p) {
  if (p == "all") {
    const auto& a = m.metrics->value("ablations", nlohmann::json::object());
    if (!a.contains(ablation)) return nullptr;
    return a[ablation].at("groups").at("aggregate").at("agg_z");
  }
  const auto* ph = diagnostics(m, "phases");
  if (!ph || !ph->contains(ablation) || !(*ph)[ablation].contains(p)) return nullptr;
  return (*ph)[ablation][p].at("agg_z");
}

int64_t phase_samples(const ModelMetrics& m, const std::string& p) {
  if (p == "all") return m.metrics->at("ablations").at("full").at("groups").at("aggregate").at("samples").get<int64_t>();
  const auto* ph = diagnostics(m, "phases");
  if (!ph || !ph->contains("full") || !(*ph)["full"].contains(p)) return 0;
  return (*ph)["full"][p].at("samples").get<int64_t>();
}

bool has_no_bev(const ModelMetrics& m) {
  const auto* ph = diagnostics(m, "phases");
  return ph && ph->contains("no-bev");
}

}  // namespace

std::string layer_diagnostics_markdown(const std::vector<ModelMetrics>& models) {
  std::ostringstream md;
  md << "| model | layer | reads | gate tanh(g) | BEV attention share |\n|---|---:|---|---:|---:|\n";
  bool any = false;
  for (const auto& m : models) {
    const auto* layers = diagnostics(m, "layers");
    if (!layers) continue;
    for (const auto& l : *layers) {
      any = true;
      md << "| " << m.name << " | " << l.at("layer").get<int>() << " | " << l.at("source").get<std::string>() << " | "
         << figure(l.at("gate"), 4) << " | " << figure(l.at("bev_attention_share"), 3) << " |\n";
    }
  }
  return any ? md.str() : "No layer diagnostics in these metrics (evaluated before they were recorded).\n";
}

std::string phase_diagnostics_markdown(const std::vector<ModelMetrics>& models) {
  std::vector<std::string> phases = phases_present(models);
  if (phases.empty()) return "No per-phase errors in these metrics (evaluated before they were recorded).\n";
  phases.push_back("all");
  std::ostringstream md;
  md << "| task group | phase | samples";
  for (size_t i = 0; i < models.size(); ++i) {
    md << " | " << models[i].name << " Agg";
    if (i > 0) md << " | " << models[i].name << " vs " << models[0].name;
    if (has_no_bev(models[i])) md << " | " << models[i].name << " no-bev Agg | no-bev Δ×";
  }
  md << " |\n|---|---|---:";
  for (size_t i = 0; i < models.size(); ++i) md << (i > 0 ? "|---:|---:" : "|---:") << (has_no_bev(models[i]) ? "|---:|---:" : "");
  md << "|\n";
  for (const auto& p : phases) {
    md << "| " << (p == "all" ? "" : phase_task_group(p)) << " | " << (p == "all" ? "**all**" : p) << " | "
       << phase_samples(models.back(), p);
    const nlohmann::json first = phase_agg(models[0], "full", p);
    for (size_t i = 0; i < models.size(); ++i) {
      const nlohmann::json full = phase_agg(models[i], "full", p);
      md << " | " << figure(full);
      if (i > 0)
        md << " | " << (full.is_number() && first.is_number() ? relative_change(full.get<double>(), first.get<double>()) : "–");
      if (has_no_bev(models[i])) {
        const nlohmann::json nb = phase_agg(models[i], "no-bev", p);
        const bool ratio = nb.is_number() && full.is_number() && full.get<double>() > 0;
        md << " | " << figure(nb) << " | " << (ratio ? format_fixed(nb.get<double>() / full.get<double>(), 2) : "–");
      }
    }
    md << " |\n";
  }
  return md.str();
}

std::string diagnostics_markdown(const std::vector<ModelMetrics>& models) {
  std::ostringstream md;
  md << "## Diagnostics — where the lidar pathway acts\n\n"
     << "### Expert cross-attention layers\n\n"
     << layer_diagnostics_markdown(models) << "\n"
     << "tanh(g): the gate on a pure-BEV cross-attention's residual (0 at initialisation). BEV attention share: "
        "the mean, over samples, heads, chunk queries and flow steps of the full-input evaluation, of the softmax "
        "mass a layer's queries put on BEV tokens (0 for a layer reading only the VLM context, 1 for one reading "
        "only BEV).\n\n"
     << "### Errors by operator phase (Agg, z-space; draw 0)\n\n"
     << phase_diagnostics_markdown(models) << "\n"
     << "The phase is the expert operator's phase group at t0, read from the task prompt it issued "
        "(docs/eval.md); the phases partition the samples, so their squared errors add up to the aggregate.";
  if (models.size() > 1) {
    std::vector<std::string> better, worse;
    for (const auto& p : phases_present(models)) {
      const auto a = phase_agg(models.front(), "full", p), b = phase_agg(models.back(), "full", p);
      if (!a.is_number() || !b.is_number()) continue;
      (b.get<double>() < a.get<double>() ? better : worse).push_back(p);
    }
    auto list = [](const std::vector<std::string>& v) {
      std::string s;
      for (const auto& p : v) s += (s.empty() ? "" : ", ") + p;
      return s.empty() ? std::string("none") : s;
    };
    md << " " << models.back().name << " has the lower Agg in: " << list(better) << "; not lower in: " << list(worse)
       << " (point estimates; phases with few samples are noisy).";
  }
  md << "\n\n";
  return md.str();
}

}  // namespace sensvla::eval

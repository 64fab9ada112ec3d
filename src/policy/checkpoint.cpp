// Policy checkpoint directory: state.json + weights.safetensors, written
// atomically and read strictly.
#include "policy/checkpoint.h"

#include <filesystem>
#include <set>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/safetensors.h"

namespace sensvla::policy {

namespace fs = std::filesystem;

namespace {
constexpr const char* kFormat = "sensvla-policy";
constexpr int kVersion = 1;

std::string resolve(const std::string& dir, const std::string& path) {
  if (path.empty() || fs::path(path).is_absolute()) return path;
  return (fs::path(dir) / path).lexically_normal().string();
}

const nlohmann::json& field(const nlohmann::json& j, const char* key, const std::string& where) {
  if (!j.contains(key)) throw_bad_input(where + ": key '" + key + "': missing");
  return j.at(key);
}
}  // namespace

PolicyState read_policy_state(const std::string& dir) {
  const std::string where = (fs::path(dir) / kStateFile).string();
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(read_file(where));
  } catch (const nlohmann::json::parse_error& e) {
    throw_bad_input(where + ": malformed JSON at byte " + std::to_string(e.byte) + ": expected a JSON object");
  }
  if (!j.is_object()) throw_bad_input(where + ": expected a JSON object");
  const auto& format = field(j, "format", where);
  if (!format.is_string() || format.get<std::string>() != kFormat)
    throw_bad_input(where + ": key 'format': expected \"" + kFormat + "\", found " + format.dump());
  const auto& version = field(j, "version", where);
  if (!version.is_number_integer() || version.get<int>() != kVersion)
    throw_bad_input(where + ": key 'version': expected " + std::to_string(kVersion) + ", found " + version.dump());
  const auto& model = field(j, "model", where);
  if (!model.is_string()) throw_bad_input(where + ": key 'model': expected \"sensvla\" or \"baseline\"");
  PolicyState s;
  s.dir = dir;
  s.kind = parse_model_kind(model.get<std::string>());
  s.config = config_from_json(field(j, "config", where).dump(), where + " (config)");
  s.stats = norm_stats_from_json(field(j, "norm_stats", where), where + " (norm_stats)");
  s.vlm_dir = resolve(dir, s.config.vlm.checkpoint);
  if (s.vlm_dir.empty()) throw_bad_input(where + ": key 'config.vlm.checkpoint': empty, expected a directory");
  if (s.kind == ModelKind::SensVLA) {
    const auto& bev = field(j, "bev_encoder", where);
    if (!bev.is_string() || bev.get<std::string>().empty())
      throw_bad_input(where + ": key 'bev_encoder': expected the BEV encoder directory");
    s.bev_encoder_dir = resolve(dir, bev.get<std::string>());
  }
  s.json = std::move(j);
  return s;
}

void save_policy_checkpoint(PolicyModel& model, const NormStats& stats, const std::string& dir,
                            const SaveOptions& options) {
  fs::create_directories(dir);
  std::vector<NamedTensor> tensors;
  std::set<std::string> names;
  for (auto& [name, p] : model->policy_parameters()) {
    tensors.push_back({name, p.detach()});
    names.insert(name);
  }
  for (const auto& [name, t] : options.ema) {
    if (!names.count(name)) throw_internal("save_policy_checkpoint: EMA tensor '" + name + "' is not a parameter");
    tensors.push_back({"ema." + name, t.detach()});
  }
  save_safetensors((fs::path(dir) / kWeightsFile).string(), tensors, {{"format", kFormat}});
  nlohmann::json j = options.extra;
  j["format"] = kFormat;
  j["version"] = kVersion;
  j["model"] = model_kind_name(model->kind);
  j["config"] = nlohmann::json::parse(config_to_json(model->config));
  j["norm_stats"] = norm_stats_to_json(stats);
  if (model->kind == ModelKind::SensVLA) {
    // The model's own directory is recorded absolute: it was resolved against
    // the working directory, not against DIR.
    j["bev_encoder"] =
        options.bev_encoder_dir.empty() ? fs::absolute(model->bev_encoder_dir).string() : options.bev_encoder_dir;
    if (j["bev_encoder"].get<std::string>().empty())
      throw_internal("save_policy_checkpoint: sensvla model without a BEV encoder directory");
  }
  write_file_atomic((fs::path(dir) / kStateFile).string(), j.dump(2) + "\n");
}

int64_t load_policy_weights(PolicyModel& model, const std::string& path, bool prefer_ema) {
  auto file = SafetensorsFile::open(path);
  std::set<std::string> unused;
  for (const auto& n : file->names()) unused.insert(n);
  int64_t from_ema = 0;
  torch::NoGradGuard no_grad;
  for (auto& [name, p] : model->policy_parameters()) {
    std::string key = prefer_ema && file->contains("ema." + name) ? "ema." + name : name;
    if (!file->contains(key)) throw_bad_input(path + ": tensor '" + name + "': missing");
    auto t = file->tensor(key);
    if (t.sizes() != p.sizes()) {
      throw_bad_input(path + ": tensor '" + key + "': expected shape " + c10::str(p.sizes()) + ", found " +
                      c10::str(t.sizes()));
    }
    if (!torch::isfinite(t.to(torch::kFloat32)).all().item<bool>())
      throw_bad_input(path + ": tensor '" + key + "': non-finite values");
    p.copy_(t);
    from_ema += key != name;
    unused.erase(name);
    unused.erase("ema." + name);
  }
  if (!unused.empty()) {
    throw_bad_input(path + ": tensor '" + *unused.begin() + "' (" + std::to_string(unused.size()) +
                    " unknown in all): expected only policy parameters and their ema. copies");
  }
  return from_ema;
}

PolicyModel load_policy_model(const PolicyState& state, const torch::Device& device) {
  auto model = build_policy_model(state.config, state.kind, device, state.vlm_dir, state.bev_encoder_dir);
  load_policy_weights(model, (fs::path(state.dir) / kWeightsFile).string(), true);
  return model;
}

}  // namespace sensvla::policy

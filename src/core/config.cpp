// TOML/JSON readers and writers for the typed configs, and their validation.
#include "core/config.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include <nlohmann/json.hpp>
#include <toml++/toml.h>

#include "core/atomic_file.h"
#include "core/error.h"

namespace sensvla {
namespace {

using nlohmann::json;

// ---------------------------------------------------------------- validation helpers

template <class T>
std::string show(const T& value) {
  return json(value).dump();
}

template <class T>
void require(bool ok, const std::string& key, const T& value, const std::string& expected) {
  if (!ok) throw_bad_input("key '" + key + "' = " + show(value) + ": expected " + expected);
}

void positive(const std::string& key, double value) { require(value > 0, key, value, "a positive number"); }
void fraction(const std::string& key, double value, bool allow_one = false) {
  require(value >= 0 && (allow_one ? value <= 1 : value < 1), key, value,
          allow_one ? "a value in [0, 1]" : "a value in [0, 1)");
}
template <class T>
void positive_all(const std::string& key, const std::vector<T>& values) {
  require(!values.empty() && std::all_of(values.begin(), values.end(), [](T x) { return x > 0; }), key, values,
          "a non-empty list of positive numbers");
}

// ---------------------------------------------------------------- retired keys

// Keys that configs and checkpoints of older runs hold, with what replaced
// them: such a file is refused with this line rather than a bare "unknown key".
std::string retired_key_note(const std::string& key) {
  if (key == "train.lora_freeze_epochs")
    return "key 'train.lora_freeze_epochs': retired; LoRA's freeze is now train.lora_freeze_share, a share of the "
           "optimizer steps (1 epoch of 30 = 0.0333), so retrain or set that key instead";
  return "";
}

void reject_unknown_key(const std::string& key, const std::vector<std::string>& known, const std::string& prefix) {
  const std::string note = retired_key_note(prefix + key);
  if (!note.empty()) throw_bad_input(note);
  const std::string hint = closest_match(key, known);
  throw_bad_input("key '" + prefix + key + "': unknown key" + (hint.empty() ? "" : " (did you mean '" + prefix + hint + "'?)"));
}

// ---------------------------------------------------------------- TOML reader

std::string toml_type(const toml::node& node) {
  std::ostringstream s;
  s << node.type();
  return s.str();
}

class TomlReader {
 public:
  TomlReader(const toml::table& table, std::string prefix) : table_(table), prefix_(std::move(prefix)) {}

  template <class T>
  void operator()(const char* key, T& field) {
    known_.push_back(key);
    if (const toml::node* node = table_.get(key)) read(*node, prefix_ + key, field);
  }

  template <class S>
  void section(const char* key, S& sub) {
    known_.push_back(key);
    const toml::node* node = table_.get(key);
    if (node == nullptr) return;
    if (!node->is_table()) throw_bad_input("key '" + prefix_ + key + "': expected a table, found " + toml_type(*node));
    TomlReader reader(*node->as_table(), prefix_ + key + ".");
    sub.visit(reader);
    reader.reject_unknown();
  }

  void reject_unknown() const {
    for (const auto& [key, unused] : table_) {
      (void)unused;
      std::string k(key.str());
      if (std::find(known_.begin(), known_.end(), k) != known_.end()) continue;
      reject_unknown_key(k, known_, prefix_);
    }
  }

 private:
  static void read(const toml::node& node, const std::string& key, int& out) {
    int64_t wide = 0;
    read(node, key, wide);
    if (wide < INT32_MIN || wide > INT32_MAX) throw_bad_input("key '" + key + "' = " + std::to_string(wide) + ": out of range");
    out = static_cast<int>(wide);
  }
  static void read(const toml::node& node, const std::string& key, int64_t& out) {
    auto v = node.value_exact<int64_t>();
    if (!v) throw_bad_input("key '" + key + "': expected an integer, found " + toml_type(node));
    out = *v;
  }
  static void read(const toml::node& node, const std::string& key, double& out) {
    auto v = node.value<double>();  // integers are accepted as floats
    if (!v || !(node.is_floating_point() || node.is_integer())) {
      throw_bad_input("key '" + key + "': expected a number, found " + toml_type(node));
    }
    out = *v;
  }
  static void read(const toml::node& node, const std::string& key, bool& out) {
    auto v = node.value_exact<bool>();
    if (!v) throw_bad_input("key '" + key + "': expected true or false, found " + toml_type(node));
    out = *v;
  }
  static void read(const toml::node& node, const std::string& key, std::string& out) {
    auto v = node.value_exact<std::string>();
    if (!v) throw_bad_input("key '" + key + "': expected a string, found " + toml_type(node));
    out = *v;
  }
  template <class T>
  static void read(const toml::node& node, const std::string& key, std::vector<T>& out) {
    const toml::array* array = node.as_array();
    if (array == nullptr) throw_bad_input("key '" + key + "': expected an array, found " + toml_type(node));
    std::vector<T> values(array->size());
    for (size_t i = 0; i < array->size(); ++i) read(*array->get(i), key + "[" + std::to_string(i) + "]", values[i]);
    out = std::move(values);
  }

  const toml::table& table_;
  std::string prefix_;
  std::vector<std::string> known_;
};

// ---------------------------------------------------------------- JSON reader / writer

class JsonWriter {
 public:
  explicit JsonWriter(json* out) : out_(out) {}
  template <class T>
  void operator()(const char* key, const T& field) { (*out_)[key] = field; }
  template <class S>
  void section(const char* key, S& sub) {
    json child = json::object();
    JsonWriter writer(&child);
    sub.visit(writer);
    (*out_)[key] = child;
  }

 private:
  json* out_;
};

class JsonReader {
 public:
  JsonReader(const json& object, std::string prefix) : object_(object), prefix_(std::move(prefix)) {}

  template <class T>
  void operator()(const char* key, T& field) {
    known_.push_back(key);
    auto it = object_.find(key);
    if (it == object_.end()) return;
    try {
      field = it->template get<T>();
    } catch (const json::exception&) {
      throw_bad_input("key '" + prefix_ + key + "': wrong type, found " + it->dump());
    }
  }
  template <class S>
  void section(const char* key, S& sub) {
    known_.push_back(key);
    auto it = object_.find(key);
    if (it == object_.end()) return;
    if (!it->is_object()) throw_bad_input("key '" + prefix_ + key + "': expected an object");
    JsonReader reader(*it, prefix_ + key + ".");
    sub.visit(reader);
    reader.reject_unknown();
  }
  void reject_unknown() const {
    for (const auto& [key, unused] : object_.items()) {
      (void)unused;
      if (std::find(known_.begin(), known_.end(), key) != known_.end()) continue;
      reject_unknown_key(key, known_, prefix_);
    }
  }

 private:
  const json& object_;
  std::string prefix_;
  std::vector<std::string> known_;
};

void apply_toml(Config* config, const std::string& text, const std::string& source) {
  toml::table table;
  try {
    table = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    const auto& where = e.source().begin;
    throw_bad_input(source + ":" + std::to_string(where.line) + ":" + std::to_string(where.column) +
                    ": invalid TOML: " + std::string(e.description()));
  }
  TomlReader reader(table, "");
  config->visit(reader);
  reader.reject_unknown();
}

size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diagonal = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

}  // namespace

std::string closest_match(const std::string& word, const std::vector<std::string>& candidates) {
  std::string best;
  size_t best_distance = SIZE_MAX;
  for (const auto& c : candidates) {
    size_t d = edit_distance(word, c);
    if (d < best_distance) {
      best_distance = d;
      best = c;
    }
  }
  // Suggest only when less than half the word would have to change.
  return best_distance * 2 <= std::max(word.size(), size_t{2}) ? best : "";
}

// ---------------------------------------------------------------- validate()

void DataConfig::validate() const {
  positive("data.control_hz", control_hz);
  require(chunk_length > 0, "data.chunk_length", chunk_length, "a positive integer");
  require(chunk_stride > 0, "data.chunk_stride", chunk_stride, "a positive integer");
  require(history_length >= 0, "data.history_length", history_length, "an integer >= 0");
  require(history_stride > 0, "data.history_stride", history_stride, "a positive integer");
  positive("data.lidar_window_s", lidar_window_s);
  require(min_lidar_sweeps >= 1, "data.min_lidar_sweeps", min_lidar_sweeps, "an integer >= 1");
  positive("data.camera_max_age_s", camera_max_age_s);
  positive("data.sensor_tolerance_s", sensor_tolerance_s);
  fraction("data.val_fraction", val_fraction);
  fraction("data.test_fraction", test_fraction);
  require(val_fraction + test_fraction < 1, "data.test_fraction", test_fraction,
          "a value that leaves a training split (data.val_fraction + data.test_fraction < 1)");
}

void VlmConfig::validate() const {
  require(n_layers >= 3, "vlm.n_layers", n_layers, "at least 3 (DeepStack injects into layers 0-2)");
  require(lora_rank >= 0, "vlm.lora_rank", lora_rank, "an integer >= 0 (0 disables LoRA)");
  require(lora_alpha > 0, "vlm.lora_alpha", lora_alpha, "a positive number");
  fraction("vlm.lora_dropout", lora_dropout);
  require(lora_layers >= 0 && lora_layers <= n_layers, "vlm.lora_layers", lora_layers,
          "between 0 and vlm.n_layers (" + std::to_string(n_layers) + ")");
  static const std::vector<std::string> kTargets = {"q_proj", "k_proj", "v_proj", "o_proj",
                                                    "gate_proj", "up_proj", "down_proj"};
  for (const auto& t : lora_targets) {
    require(std::find(kTargets.begin(), kTargets.end(), t) != kTargets.end(), "vlm.lora_targets", t,
            "one of q_proj, k_proj, v_proj, o_proj, gate_proj, up_proj, down_proj");
  }
  require(image_max_pixels >= 32 * 32, "vlm.image_max_pixels", image_max_pixels, "at least 1024 (one 32x32 block)");
  require(state_mlp_hidden > 0, "vlm.state_mlp_hidden", state_mlp_hidden, "a positive integer");
}

void HistoryConfig::validate() const {
  require(channels.size() == 3, "history.channels", channels, "three stage widths");
  positive_all("history.channels", channels);
  require(tokens >= 1, "history.tokens", tokens, "1 (mean pool) or more Perceiver tokens");
  require(resampler_depth >= 1, "history.resampler_depth", resampler_depth, "an integer >= 1");
}

int LidarConfig::grid_x() const { return static_cast<int>(std::lround((x_max - x_min) / pillar_size)); }
int LidarConfig::grid_y() const { return static_cast<int>(std::lround((y_max - y_min) / pillar_size)); }

void LidarConfig::validate() const {
  positive("lidar.pillar_size", pillar_size);
  require(x_max > x_min, "lidar.x_max", x_max, "greater than lidar.x_min (" + show(x_min) + ")");
  require(y_max > y_min, "lidar.y_max", y_max, "greater than lidar.y_min (" + show(y_min) + ")");
  require(z_max > z_min, "lidar.z_max", z_max, "greater than lidar.z_min (" + show(z_min) + ")");
  auto whole = [&](double extent) { return std::fabs(extent / pillar_size - std::round(extent / pillar_size)) < 1e-6; };
  require(whole(x_max - x_min), "lidar.x_max", x_max, "x range to be a whole number of pillars");
  require(whole(y_max - y_min), "lidar.y_max", y_max, "y range to be a whole number of pillars");
  require(max_points_per_pillar > 0, "lidar.max_points_per_pillar", max_points_per_pillar, "a positive integer");
  require(max_pillars > 0, "lidar.max_pillars", max_pillars, "a positive integer");
  require(pfn_channels > 0, "lidar.pfn_channels", pfn_channels, "a positive integer");
  positive_all("lidar.layer_nums", layer_nums);
  positive_all("lidar.layer_strides", layer_strides);
  positive_all("lidar.num_filters", num_filters);
  positive_all("lidar.upsample_strides", upsample_strides);
  positive_all("lidar.upsample_filters", upsample_filters);
  size_t levels = layer_nums.size();
  for (const auto* list : {&layer_strides, &num_filters, &upsample_strides, &upsample_filters}) {
    require(list->size() == levels, "lidar.layer_strides/num_filters/upsample_*", *list,
            std::to_string(levels) + " entries, one per backbone block (as lidar.layer_nums)");
  }
  int total_stride = 1;
  for (size_t i = 0; i < levels; ++i) {
    total_stride *= layer_strides[i];
    require(total_stride % upsample_strides[i] == 0 || upsample_strides[i] % total_stride == 0,
            "lidar.upsample_strides", upsample_strides, "strides that bring every level to one resolution");
  }
}

void BevConfig::validate() const {
  require(tokens > 0, "bev.tokens", tokens, "a positive integer");
  require(resampler_depth >= 1, "bev.resampler_depth", resampler_depth, "an integer >= 1");
  fraction("bev.token_dropout", token_dropout);
}

void ExpertConfig::validate() const {
  require(heads > 0, "expert.heads", heads, "a positive integer");
  require(width > 0 && width % heads == 0, "expert.width", width,
          "a positive multiple of expert.heads (" + std::to_string(heads) + ")");
  fraction("expert.dropout", dropout);
  require(layers >= 2, "expert.layers", layers, "at least 2 (one self-attention layer, then cross layers)");
  require(static_cast<int>(cross_sources.size()) == layers - 1, "expert.cross_sources", cross_sources,
          std::to_string(layers - 1) + " entries, one per layer after layer 0");
  for (const auto& s : cross_sources) {
    require(s == "vlm" || s == "bev" || s == "both", "expert.cross_sources", s, "vlm, bev or both");
  }
  require(time_embed_dim > 0 && time_embed_dim % 2 == 0, "expert.time_embed_dim", time_embed_dim,
          "a positive even integer");
}

void FlowConfig::validate() const {
  positive("flow.beta_a", beta_a);
  positive("flow.beta_b", beta_b);
  require(loss_weights.size() == 6, "flow.loss_weights", loss_weights, "6 weights, one per action component");
  require(std::all_of(loss_weights.begin(), loss_weights.end(), [](double w) { return w >= 0; }),
          "flow.loss_weights", loss_weights, "non-negative weights");
  require(solver == "euler" || solver == "midpoint", "flow.solver", solver, "euler or midpoint");
  require(steps > 0, "flow.steps", steps, "a positive integer");
}

void TrainConfig::validate() const {
  for (auto [key, value] : {std::pair{"train.lr_expert", lr_expert}, {"train.lr_bev_resampler", lr_bev_resampler},
                            {"train.lr_lora", lr_lora}}) {
    require(value >= 0, key, value, "a learning rate >= 0");
  }
  require(weight_decay >= 0, "train.weight_decay", weight_decay, "a value >= 0");
  fraction("train.warmup_fraction", warmup_fraction);
  require(batch_size > 0, "train.batch_size", batch_size, "a positive integer");
  require(grad_accum > 0, "train.grad_accum", grad_accum, "a positive integer");
  require(epochs > 0, "train.epochs", epochs, "a positive integer");
  fraction("train.lora_freeze_share", lora_freeze_share, /*allow_one=*/true);
  fraction("train.ema_decay", ema_decay);
  fraction("train.history_step_dropout", history_step_dropout);
  fraction("train.history_full_dropout", history_full_dropout);
  require(keep_last >= 1, "train.keep_last", keep_last, "an integer >= 1");
}

void Config::validate() const {
  require(!name.empty(), "name", name, "a non-empty configuration name");
  data.validate();
  vlm.validate();
  history.validate();
  lidar.validate();
  bev.validate();
  expert.validate();
  flow.validate();
  train.validate();
}

// ---------------------------------------------------------------- entry points

// Runs `step`, prefixing any BadInput message with `source` unless it already starts with it.
template <class F>
void attributed(const std::string& source, F step) {
  try {
    step();
  } catch (const Error& e) {
    std::string what = e.what();
    throw_bad_input(what.rfind(source, 0) == 0 ? what : source + ": " + what);
  }
}

Config parse_config(const std::string& text, const std::string& source, const std::vector<std::string>& overrides) {
  Config config;
  attributed(source, [&] { apply_toml(&config, text, source); });
  for (const auto& o : overrides) {
    std::string where = "override '" + o + "'";
    attributed(where, [&] {
      if (o.find('=') == std::string::npos) throw_bad_input("expected key=value");
      apply_toml(&config, o, where);
    });
  }
  attributed(source, [&] { config.validate(); });
  return config;
}

Config load_config(const std::string& path, const std::vector<std::string>& overrides) {
  return parse_config(read_file(path), path, overrides);
}

std::string config_to_json(const Config& config) {
  json out = json::object();
  JsonWriter writer(&out);
  const_cast<Config&>(config).visit(writer);
  return out.dump(2);
}

Config config_from_json(const std::string& text, const std::string& source) {
  Config config;
  try {
    json doc = json::parse(text);
    if (!doc.is_object()) throw_bad_input("expected a JSON object");
    JsonReader reader(doc, "");
    config.visit(reader);
    reader.reject_unknown();
    // Saved before the test split existed: that run split into train and val only.
    if (doc.contains("data") && doc["data"].is_object() && !doc["data"].contains("test_fraction"))
      config.data.test_fraction = 0;
    config.validate();
  } catch (const json::parse_error& e) {
    throw_bad_input(source + ": invalid JSON at byte " + std::to_string(e.byte));
  } catch (const Error& e) {
    throw_bad_input(source + ": " + e.what());
  }
  return config;
}

namespace {
std::string json_difference_at(const json& a, const json& b, const std::string& a_name, const std::string& b_name,
                               const std::string& path) {
  auto key = [&](const std::string& k) { return path.empty() ? k : path + "." + k; };
  if (a.is_object() && b.is_object()) {
    for (const auto& [k, v] : a.items()) {
      if (!b.contains(k)) return key(k) + ": " + a_name + " " + v.dump() + ", " + b_name + " absent";
      std::string d = json_difference_at(v, b[k], a_name, b_name, key(k));
      if (!d.empty()) return d;
    }
    for (const auto& [k, v] : b.items())
      if (!a.contains(k)) return key(k) + ": " + a_name + " absent, " + b_name + " " + v.dump();
    return "";
  }
  return a == b ? "" : path + ": " + a_name + " " + a.dump() + ", " + b_name + " " + b.dump();
}
}  // namespace

std::string json_difference(const json& a, const json& b, const std::string& a_name, const std::string& b_name) {
  return json_difference_at(a, b, a_name, b_name, "");
}

std::string config_difference(const Config& a, const Config& b, const std::string& a_name, const std::string& b_name) {
  return json_difference(json::parse(config_to_json(a)), json::parse(config_to_json(b)), a_name, b_name);
}

}  // namespace sensvla

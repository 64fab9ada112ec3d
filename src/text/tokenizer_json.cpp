// Each section of tokenizer.json is checked by its own small function; a
// message names the file, the JSON key and what was expected versus found.
#include "text/tokenizer_json.h"

#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "text/byte_level.h"

namespace sensvla::text {
namespace {

using nlohmann::json;

struct Context {
  const std::string& source;
  [[noreturn]] void fail(const std::string& key, const std::string& problem) const {
    throw_bad_input(source + ": " + key + ": " + problem);
  }
  // Values of an unsupported shape are quoted, shortened, in the message.
  static std::string quote(const json& value) {
    std::string text = value.dump();
    return text.size() > 80 ? text.substr(0, 77) + "..." : text;
  }
  void expect_type(const json& node, const std::string& key, const std::string& type) const {
    if (!node.is_object() || node.value("type", std::string()) != type) {
      fail(key, "expected type \"" + type + "\", found " + quote(node));
    }
  }
  void expect_bool(const json& node, const std::string& key, const char* field, bool expected) const {
    if (node.contains(field) && !node[field].is_null() && node[field] != expected) {
      fail(key + "." + field, std::string("expected ") + (expected ? "true" : "false") + ", found " +
                                  quote(node[field]) + " (unsupported)");
    }
  }
};

void read_normalizer(const json& node, const Context& ctx, TokenizerSpec* spec) {
  if (node.is_null()) return;
  // A Sequence holding exactly one NFC is the same normaliser.
  const json* single = &node;
  if (node.is_object() && node.value("type", "") == "Sequence" && node.contains("normalizers") &&
      node["normalizers"].is_array() && node["normalizers"].size() == 1) {
    single = &node["normalizers"][0];
  }
  ctx.expect_type(*single, "normalizer", "NFC");
  spec->nfc = true;
}

void read_split(const json& split, const Context& ctx, TokenizerSpec* spec) {
  const std::string key = "pre_tokenizer.pretokenizers[0]";
  ctx.expect_type(split, key, "Split");
  if (!split.contains("pattern") || !split["pattern"].is_object() || !split["pattern"].contains("Regex") ||
      !split["pattern"]["Regex"].is_string()) {
    ctx.fail(key + ".pattern", "expected {\"Regex\": string}, found " + Context::quote(split.value("pattern", json())));
  }
  if (split.value("behavior", "") != "Isolated") {
    ctx.fail(key + ".behavior", "expected \"Isolated\", found " + Context::quote(split.value("behavior", json())));
  }
  ctx.expect_bool(split, key, "invert", false);
  spec->split_pattern = split["pattern"]["Regex"].get<std::string>();
}

void read_pre_tokenizer(const json& node, const Context& ctx, TokenizerSpec* spec) {
  ctx.expect_type(node, "pre_tokenizer", "Sequence");
  const json& steps = node.value("pretokenizers", json::array());
  if (!steps.is_array() || steps.size() != 2) {
    ctx.fail("pre_tokenizer.pretokenizers", "expected [Split, ByteLevel], found " + Context::quote(steps));
  }
  read_split(steps[0], ctx, spec);
  const std::string key = "pre_tokenizer.pretokenizers[1]";
  ctx.expect_type(steps[1], key, "ByteLevel");
  ctx.expect_bool(steps[1], key, "add_prefix_space", false);
  ctx.expect_bool(steps[1], key, "use_regex", false);
}

// The decoder and post-processor must be ByteLevel (or absent). Their
// add_prefix_space, trim_offsets and use_regex flags only shape offsets (the
// ByteLevel decoder maps characters to bytes whatever they say), so any
// boolean is accepted: transformers 5 writes them as true when it re-saves
// a Qwen3 tokenizer.json, and the ids and decoded text stay the same.
void read_byte_level_or_null(const json& node, const char* key, const Context& ctx) {
  if (node.is_null()) return;
  ctx.expect_type(node, key, "ByteLevel");
  for (const char* field : {"add_prefix_space", "trim_offsets", "use_regex"}) {
    if (node.contains(field) && !node[field].is_null() && !node[field].is_boolean()) {
      ctx.fail(std::string(key) + "." + field, "expected a boolean, found " + Context::quote(node[field]));
    }
  }
}

std::string token_bytes(const std::string& spelled, const std::string& key, const Context& ctx) {
  std::string bytes;
  if (!byte_level_to_bytes(spelled, &bytes)) {
    ctx.fail(key, "token " + Context::quote(spelled) + " has characters outside the byte-level alphabet");
  }
  return bytes;
}

void read_model_options(const json& model, const Context& ctx) {
  ctx.expect_type(model, "model", "BPE");
  if (model.contains("dropout") && !model["dropout"].is_null()) {
    ctx.fail("model.dropout", "expected null, found " + Context::quote(model["dropout"]) + " (unsupported)");
  }
  for (const char* field : {"continuing_subword_prefix", "end_of_word_suffix"}) {
    if (model.contains(field) && !model[field].is_null() && model[field] != "") {
      ctx.fail(std::string("model.") + field, "expected \"\" or null, found " + Context::quote(model[field]));
    }
  }
  ctx.expect_bool(model, "model", "byte_fallback", false);
  ctx.expect_bool(model, "model", "ignore_merges", false);
}

void read_vocab(const json& model, const Context& ctx, TokenizerSpec* spec) {
  if (!model.contains("vocab") || !model["vocab"].is_object()) ctx.fail("model.vocab", "expected an object");
  spec->vocab.reserve(model["vocab"].size());
  for (const auto& [spelled, id] : model["vocab"].items()) {
    if (!id.is_number_integer() || id.get<int64_t>() < 0 || id.get<int64_t>() > INT32_MAX) {
      ctx.fail("model.vocab[" + Context::quote(spelled) + "]", "expected an id >= 0, found " + Context::quote(id));
    }
    spec->vocab.emplace_back(token_bytes(spelled, "model.vocab", ctx), id.get<int32_t>());
  }
}

// Merges come as "left right" strings (older files) or [left, right] pairs.
void read_merges(const json& model, const Context& ctx, TokenizerSpec* spec) {
  if (!model.contains("merges") || !model["merges"].is_array()) ctx.fail("model.merges", "expected an array");
  const json& merges = model["merges"];
  spec->merges.reserve(merges.size());
  for (size_t i = 0; i < merges.size(); ++i) {
    const json& m = merges[i];
    const std::string key = "model.merges[" + std::to_string(i) + "]";
    std::string left, right;
    if (m.is_string()) {
      const std::string& s = m.get_ref<const std::string&>();
      size_t space = s.find(' ');
      if (space == std::string::npos || s.find(' ', space + 1) != std::string::npos) {
        ctx.fail(key, "expected \"left right\", found " + Context::quote(m));
      }
      left = s.substr(0, space);
      right = s.substr(space + 1);
    } else if (m.is_array() && m.size() == 2 && m[0].is_string() && m[1].is_string()) {
      left = m[0].get<std::string>();
      right = m[1].get<std::string>();
    } else {
      ctx.fail(key, "expected a pair of strings, found " + Context::quote(m));
    }
    spec->merges.emplace_back(token_bytes(left, key, ctx), token_bytes(right, key, ctx));
  }
}

void read_added_tokens(const json& node, const Context& ctx, TokenizerSpec* spec) {
  if (node.is_null()) return;
  if (!node.is_array()) ctx.fail("added_tokens", "expected an array, found " + Context::quote(node));
  for (size_t i = 0; i < node.size(); ++i) {
    const json& t = node[i];
    const std::string key = "added_tokens[" + std::to_string(i) + "]";
    if (!t.is_object() || !t.contains("id") || !t["id"].is_number_integer() || !t.contains("content") ||
        !t["content"].is_string()) {
      ctx.fail(key, "expected {id, content, ...}, found " + Context::quote(t));
    }
    // Stripping, whole-word matching and matching after normalisation change
    // where tokens are found; none is implemented, so refuse them.
    for (const char* option : {"lstrip", "rstrip", "single_word", "normalized"}) {
      ctx.expect_bool(t, key, option, false);
    }
    std::string content = t["content"].get<std::string>();
    if (content.empty()) ctx.fail(key + ".content", "expected a non-empty string");
    spec->added_tokens.push_back({t["id"].get<int32_t>(), std::move(content), t.value("special", false)});
  }
}

void reject_if_set(const json& root, const char* key, const Context& ctx) {
  if (root.contains(key) && !root[key].is_null()) {
    ctx.fail(key, "expected null, found " + Context::quote(root[key]) + " (unsupported)");
  }
}

}  // namespace

TokenizerSpec parse_tokenizer_json(std::string_view json_text, const std::string& source) {
  Context ctx{source};
  json root;
  try {
    root = json::parse(json_text.begin(), json_text.end());
  } catch (const json::parse_error& e) {
    throw_bad_input(source + ": not valid JSON at byte " + std::to_string(e.byte) + ": " + e.what());
  }
  if (!root.is_object()) ctx.fail("(root)", "expected an object, found " + Context::quote(root));
  if (!root.contains("model")) ctx.fail("model", "missing");
  TokenizerSpec spec;
  spec.source = source;
  reject_if_set(root, "truncation", ctx);
  reject_if_set(root, "padding", ctx);
  read_normalizer(root.value("normalizer", json()), ctx, &spec);
  read_pre_tokenizer(root.value("pre_tokenizer", json()), ctx, &spec);
  read_byte_level_or_null(root.value("decoder", json()), "decoder", ctx);
  read_byte_level_or_null(root.value("post_processor", json()), "post_processor", ctx);
  read_model_options(root["model"], ctx);
  read_vocab(root["model"], ctx, &spec);
  read_merges(root["model"], ctx, &spec);
  read_added_tokens(root.value("added_tokens", json()), ctx, &spec);
  return spec;
}

TokenizerSpec load_tokenizer_spec(const std::string& path) { return parse_tokenizer_json(read_file(path), path); }

}  // namespace sensvla::text

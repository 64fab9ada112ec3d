// `sensvla tokenize --tokenizer FILE [--decode] [--json]`: the Qwen3
// tokenizer as a filter. Reads one JSON string per line on stdin and writes
// one JSON array of ids per line (--decode: arrays in, strings out), so it
// can be diffed against any other implementation line by line. --json
// collects everything into one JSON document instead.
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "command.h"
#include "core/error.h"
#include "text/tokenizer.h"
#include "text/utf8.h"

namespace sensvla::cli {
namespace {

struct TokenizeArgs {
  std::string tokenizer;
  bool decode = false;
  bool skip_special = false;
  bool json = false;
};

// Converts one input line; `where` ("stdin line N") prefixes every error.
nlohmann::json convert_line(const text::Tokenizer& tokenizer, const TokenizeArgs& args, const std::string& line,
                            const std::string& where) {
  text::require_valid_utf8(line, where.c_str());
  nlohmann::json value;
  try {
    value = nlohmann::json::parse(line);
  } catch (const nlohmann::json::parse_error& e) {
    throw_bad_input(where + ": not valid JSON at byte " + std::to_string(e.byte) + ": " + e.what());
  }
  try {
    if (!args.decode) {
      if (!value.is_string()) throw_bad_input("expected a JSON string, found " + std::string(value.type_name()));
      return tokenizer.encode(value.get_ref<const std::string&>());
    }
    if (!value.is_array()) throw_bad_input("expected a JSON array of ids, found " + std::string(value.type_name()));
    std::vector<int32_t> ids;
    for (const auto& id : value) {
      if (!id.is_number_integer()) throw_bad_input("expected integer ids, found " + id.dump());
      ids.push_back(static_cast<int32_t>(std::clamp<int64_t>(id.get<int64_t>(), -1, INT32_MAX)));
    }
    return tokenizer.decode(ids, args.skip_special);
  } catch (const Error& e) {
    if (e.kind() != Error::Kind::BadInput) throw;
    throw_bad_input(where + ": " + e.what());
  }
}

void tokenize(const TokenizeArgs& args) {
  auto tokenizer = text::Tokenizer::load(args.tokenizer);
  nlohmann::json all = nlohmann::json::array();
  size_t tokens = 0, lines = 0;
  std::string line;
  while (std::getline(std::cin, line)) {
    ++lines;
    if (!line.empty() && line.back() == '\r') line.pop_back();  // tolerate CRLF line ends
    nlohmann::json result = convert_line(*tokenizer, args, line, "stdin line " + std::to_string(lines));
    tokens += result.is_array() ? result.size() : 0;
    if (args.json) {
      all.push_back(std::move(result));
    } else {
      std::string text = result.dump() + "\n";
      std::fwrite(text.data(), 1, text.size(), stdout);
    }
  }
  if (args.json) {
    nlohmann::json doc = {{"tokenizer", args.tokenizer}, {"lines", lines}};
    if (args.decode) {
      doc["texts"] = std::move(all);
    } else {
      doc["tokens"] = tokens;
      doc["ids"] = std::move(all);
    }
    std::printf("%s\n", doc.dump().c_str());
  }
}

void setup(CLI::App& root) {
  auto* cmd = root.add_subcommand("tokenize", "Encode JSON strings to token ids (one per line), or decode ids back");
  auto args = std::make_shared<TokenizeArgs>();
  cmd->add_option("--tokenizer", args->tokenizer, "a Hugging Face tokenizer.json (Qwen3 byte-level BPE)")->required();
  cmd->add_flag("--decode", args->decode, "read JSON arrays of ids and write JSON strings");
  cmd->add_flag("--skip-special", args->skip_special, "with --decode, drop special tokens such as <|im_start|>");
  cmd->add_flag("--json", args->json, "write one JSON document with every result instead of one line each");
  cmd->callback([args] { tokenize(*args); });
}

}  // namespace

SENSVLA_COMMAND("tokenize", setup);

}  // namespace sensvla::cli

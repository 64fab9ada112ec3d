// `sensvla tokenize --tokenizer FILE [--decode] [--json]`: the Qwen3
// tokenizer as a filter. Reads one JSON string per line on stdin and writes
// one JSON array of ids per line (--decode: arrays in, strings out), so it
// can be diffed against any other implementation line by line. --json
// collects everything into one JSON document instead.
//
// The I/O is built to run at the library's speed: stdin is read in large
// chunks, a line that is one quoted string is decoded by hand (in place when
// it has no escapes), ids are written with
// std::to_chars into one buffer, and output is flushed only when the buffer
// is full or before waiting for more input, so a pipe fed one line at a time
// still answers each line at once. Anything unusual goes through
// nlohmann::json, which also words the errors.
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstdint>
#include <cstring>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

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

// Buffered stdout; write errors (a full disk, a closed pipe) are reported.
class Output {
 public:
  static constexpr size_t kFlushBytes = size_t{1} << 20;
  std::string& buffer() { return buf_; }
  void maybe_flush() {
    if (buf_.size() >= kFlushBytes) flush();
  }
  void flush() {
    for (size_t at = 0; at < buf_.size();) {
      ssize_t n = ::write(STDOUT_FILENO, buf_.data() + at, buf_.size() - at);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) throw_bad_input(std::string("stdout: write failed: ") + std::strerror(errno));
      at += static_cast<size_t>(n);
    }
    buf_.clear();
  }

 private:
  std::string buf_;
};

// Lines of stdin, read in chunks; `before_wait` runs each time the reader
// has used up what arrived and must block for more.
class InputLines {
 public:
  template <class BeforeWait>
  bool next(std::string_view* line, BeforeWait&& before_wait) {
    for (;;) {
      const char* begin = buf_.data() + pos_;
      const void* nl = std::memchr(begin, '\n', end_ - pos_);
      if (nl != nullptr) {
        size_t len = static_cast<size_t>(static_cast<const char*>(nl) - begin);
        *line = std::string_view(begin, len);
        pos_ += len + 1;
        return true;
      }
      if (eof_) {
        if (pos_ == end_) return false;
        *line = std::string_view(begin, end_ - pos_);  // a last line without '\n'
        pos_ = end_;
        return true;
      }
      refill(before_wait);
    }
  }

 private:
  template <class BeforeWait>
  void refill(BeforeWait&& before_wait) {
    std::memmove(buf_.data(), buf_.data() + pos_, end_ - pos_);
    end_ -= pos_;
    pos_ = 0;
    if (end_ == buf_.size()) buf_.resize(buf_.size() * 2);  // a line longer than the buffer
    before_wait();
    for (;;) {
      ssize_t n = ::read(STDIN_FILENO, buf_.data() + end_, buf_.size() - end_);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) throw_bad_input(std::string("stdin: read failed: ") + std::strerror(errno));
      if (n == 0) eof_ = true;
      end_ += static_cast<size_t>(n);
      return;
    }
  }

  std::vector<char> buf_ = std::vector<char>(size_t{1} << 20);
  size_t pos_ = 0, end_ = 0;
  bool eof_ = false;
};

nlohmann::json parse_json(std::string_view line) {
  try {
    return nlohmann::json::parse(line.begin(), line.end());
  } catch (const nlohmann::json::parse_error& e) {
    throw_bad_input("not valid JSON at byte " + std::to_string(e.byte) + ": " + e.what());
  }
}

// Appends the UTF-8 of a \uXXXX escape (a surrogate pair takes two) at
// body[*i] (just after the backslash-u); false if it is not well formed.
bool unescape_u(std::string_view body, size_t* i, std::string* out) {
  auto hex4 = [&](size_t at, uint32_t* v) {
    if (at + 4 > body.size()) return false;
    auto [end, ec] = std::from_chars(body.data() + at, body.data() + at + 4, *v, 16);
    return ec == std::errc() && end == body.data() + at + 4;
  };
  uint32_t cp = 0;
  if (!hex4(*i, &cp)) return false;
  *i += 4;
  if (cp >= 0xD800 && cp <= 0xDBFF) {
    uint32_t low = 0;
    if (*i + 1 >= body.size() || body[*i] != '\\' || body[*i + 1] != 'u' || !hex4(*i + 2, &low) || low < 0xDC00 ||
        low > 0xDFFF) {
      return false;
    }
    *i += 6;
    cp = 0x10000 + ((cp - 0xD800) << 10) + (low - 0xDC00);
  } else if (cp >= 0xDC00 && cp <= 0xDFFF) {
    return false;
  }
  text::append_utf8(out, static_cast<char32_t>(cp));
  return true;
}

// Decodes the body of a JSON string literal into *out; false on anything a
// JSON parser would reject (then nlohmann::json words the error).
bool unescape_json(std::string_view body, std::string* out) {
  out->clear();
  out->reserve(body.size());
  for (size_t i = 0; i < body.size();) {
    size_t run = i;  // copy up to the next escape in one piece
    for (; run < body.size() && body[run] != '\\'; ++run) {
      if (body[run] == '"' || static_cast<unsigned char>(body[run]) < 0x20) return false;
    }
    out->append(body.substr(i, run - i));
    if (run == body.size()) break;
    i = run + 1;
    if (i >= body.size()) return false;
    const char e = body[i++];
    static constexpr std::string_view kEscapes = "\"\\/bfnrt", kMeanings = "\"\\/\b\f\n\r\t";
    if (e == 'u') {
      if (!unescape_u(body, &i, out)) return false;
    } else if (size_t k = kEscapes.find(e); k != std::string_view::npos) {
      out->push_back(kMeanings[k]);
    } else {
      return false;
    }
  }
  return true;
}

// The text of a line holding one JSON string. A plain quoted string (no
// backslash, quote or control character inside) is its own bytes; one with
// escapes is decoded into *storage; anything else goes to the JSON parser.
std::string_view json_string(std::string_view line, std::string* storage) {
  if (line.size() >= 2 && line.front() == '"' && line.back() == '"') {
    std::string_view body = line.substr(1, line.size() - 2);
    bool plain = std::none_of(body.begin(), body.end(), [](char c) {
      return c == '"' || c == '\\' || static_cast<unsigned char>(c) < 0x20;
    });
    if (plain) return body;
    if (unescape_json(body, storage)) return *storage;
  }
  nlohmann::json value = parse_json(line);
  if (!value.is_string()) throw_bad_input(std::string("expected a JSON string, found ") + value.type_name());
  *storage = value.get<std::string>();
  return *storage;
}

// The ids of a line holding one JSON array of integers. "[1,2, 3]" is read
// directly; anything else (negative or huge numbers, other JSON) is parsed.
std::vector<int32_t> json_ids(std::string_view line) {
  std::vector<int32_t> ids;
  auto skip_space = [&](size_t i) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    return i;
  };
  size_t i = skip_space(0);
  bool plain = i < line.size() && line[i] == '[';
  i = skip_space(i + 1);
  if (plain && i < line.size() && line[i] == ']') return ids;
  while (plain) {
    if (i + 1 < line.size() && line[i] == '0' && line[i + 1] >= '0' && line[i + 1] <= '9') break;  // JSON: no 01
    int32_t id = 0;
    auto [end, ec] = std::from_chars(line.data() + i, line.data() + line.size(), id);
    if (ec != std::errc() || id < 0) break;
    ids.push_back(id);
    i = skip_space(static_cast<size_t>(end - line.data()));
    if (i < line.size() && line[i] == ',') {
      i = skip_space(i + 1);
    } else if (i < line.size() && line[i] == ']' && skip_space(i + 1) == line.size()) {
      return ids;
    } else {
      break;
    }
  }
  nlohmann::json value = parse_json(line);
  if (!value.is_array()) throw_bad_input(std::string("expected a JSON array of ids, found ") + value.type_name());
  ids.clear();
  for (const auto& id : value) {
    if (!id.is_number_integer()) throw_bad_input("expected integer ids, found " + id.dump());
    ids.push_back(static_cast<int32_t>(std::clamp<int64_t>(id.get<int64_t>(), -1, INT32_MAX)));
  }
  return ids;
}

void append_ids(const std::vector<int32_t>& ids, std::string* out) {
  out->push_back('[');
  char digits[16];
  for (size_t i = 0; i < ids.size(); ++i) {
    if (i > 0) out->push_back(',');
    auto result = std::to_chars(digits, digits + sizeof digits, ids[i]);
    out->append(digits, static_cast<size_t>(result.ptr - digits));
  }
  out->push_back(']');
}

// Converts one input line and appends its JSON result (no newline) to *out;
// returns the number of ids it encoded. `line_no` names the line in errors.
size_t convert_line(const text::Tokenizer& tokenizer, const TokenizeArgs& args, std::string_view line,
                    size_t line_no, std::string* out) {
  const std::string where = "stdin line " + std::to_string(line_no);
  text::require_valid_utf8(line, where.c_str());
  try {
    if (!args.decode) {
      std::string storage;
      std::vector<int32_t> ids = tokenizer.encode(json_string(line, &storage));
      append_ids(ids, out);
      return ids.size();
    }
    out->append(nlohmann::json(tokenizer.decode(json_ids(line), args.skip_special)).dump());
    return 0;
  } catch (const Error& e) {
    if (e.kind() != Error::Kind::BadInput) throw;
    throw_bad_input(where + ": " + e.what());
  }
}

void tokenize(const TokenizeArgs& args) {
  auto tokenizer = text::Tokenizer::load(args.tokenizer);
  Output output;
  std::string& out = output.buffer();
  std::string results;  // --json: the array's elements, comma-separated
  size_t tokens = 0, lines = 0;
  InputLines input;
  std::string_view line;
  // Before blocking on stdin, hand out what is done (line mode only).
  auto before_wait = [&] {
    if (!args.json) output.flush();
  };
  try {
    while (input.next(&line, before_wait)) {
      ++lines;
      if (!line.empty() && line.back() == '\r') line.remove_suffix(1);  // tolerate CRLF line ends
      if (args.json) {
        if (lines > 1) results.push_back(',');
        tokens += convert_line(*tokenizer, args, line, lines, &results);
      } else {
        tokens += convert_line(*tokenizer, args, line, lines, &out);  // appends only on success
        out.push_back('\n');
        output.maybe_flush();
      }
    }
  } catch (const Error&) {
    if (!args.json) output.flush();  // the lines before the bad one, as unbuffered output would have them
    throw;
  }
  if (args.json) {
    // The keys in nlohmann's (sorted) order, as one compact document.
    const std::string name = nlohmann::json(args.tokenizer).dump();
    const std::string count = std::to_string(lines);
    if (args.decode) {
      out += "{\"lines\":" + count + ",\"texts\":[" + results + "],\"tokenizer\":" + name + "}\n";
    } else {
      out += "{\"ids\":[" + results + "],\"lines\":" + count + ",\"tokenizer\":" + name +
             ",\"tokens\":" + std::to_string(tokens) + "}\n";
    }
  }
  output.flush();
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

// Small helpers shared by the test suites: scratch directories, whole-file
// I/O, and running the sensvla binary as a user would.
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>

#include "core/build_paths.h"
#include "core/error.h"

namespace sensvla::testing {

// A fresh directory under $TMPDIR, removed with everything in it.
class TempDir {
 public:
  TempDir() {
    std::string pattern = (std::filesystem::temp_directory_path() / "sensvla-test-XXXXXX").string();
    if (mkdtemp(pattern.data()) == nullptr) std::abort();
    path_ = pattern;
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  std::string path() const { return path_; }
  std::string file(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

inline void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

inline std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// The message of the sensvla::Error that `f` throws, or "" if it throws none.
inline std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

struct RunResult {
  int exit_code = -1;
  std::string out;  // stdout
  std::string err;  // stderr
};

// Runs a shell command line, capturing stdout and stderr separately.
inline RunResult run(const std::string& command, const std::string& stdin_text = "") {
  char err_path[] = "/tmp/sensvla-stderr-XXXXXX";
  int err_fd = mkstemp(err_path);
  close(err_fd);
  char in_path[] = "/tmp/sensvla-stdin-XXXXXX";
  int in_fd = mkstemp(in_path);
  close(in_fd);
  write_bytes(in_path, stdin_text);
  std::string full = command + " <" + in_path + " 2>" + err_path;
  RunResult result;
  FILE* pipe = popen(full.c_str(), "r");
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), pipe)) > 0) result.out.append(buf.data(), n);
  int status = pclose(pipe);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  result.err = read_bytes(err_path);
  unlink(err_path);
  unlink(in_path);
  return result;
}

inline std::string sensvla_binary() { return std::string(sensvla::build_paths::binary_dir()) + "/apps/sensvla/sensvla"; }
inline std::string source_path(const std::string& relative) { return std::string(sensvla::build_paths::source_dir()) + "/" + relative; }

// node and the pinned MCAP reference packages (third_party/npm) are present:
// the interop tests skip themselves otherwise. Checked once per process.
inline bool have_mcap_node() {
  static const bool ok = run("node --version").exit_code == 0 &&
                         std::filesystem::exists(source_path("third_party/npm/node_modules/@mcap/core")) &&
                         std::filesystem::exists(source_path("third_party/npm/node_modules/@foxglove/rosmsg2-serialization"));
  return ok;
}

// The pinned Python environment (requirements.txt) the build was configured
// with, where the parity tests run their references (transformers, peft,
// tokenizers, mcap, rosbags, safetensors). "" when the build has none; the
// parity tests then skip, naming scripts/setup.sh. Checked once per process.
inline std::string reference_python() {
  static const std::string python = [] {
    std::string p = sensvla::build_paths::python();
    return !p.empty() && std::filesystem::exists(p) ? p : std::string();
  }();
  return python;
}

// Runs a reference script from scripts/reference/ with the pinned Python.
inline RunResult run_reference(const std::string& script_and_args, const std::string& input = "") {
  return run(reference_python() + " " + source_path("scripts/reference/") + script_and_args, input);
}

}  // namespace sensvla::testing

// `sensvla weights inspect PATH`: what a safetensors file or checkpoint
// directory holds, validated strictly, optionally with per-tensor SHA-256 so
// two checkpoints can be compared tensor by tensor.
#include <cstdio>
#include <map>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "command.h"
#include "core/progress.h"
#include "core/safetensors.h"
#include "core/sha256.h"

namespace sensvla::cli {
namespace {

struct InspectArgs {
  std::string path;
  bool json = false;
  bool verbose = false;
  bool checksum = false;
};

std::string shape_text(const std::vector<int64_t>& shape) {
  std::string s = "[";
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
}

// SHA-256 of a tensor's bytes, in slices so the progress bar moves on big tensors.
std::string tensor_sha256(const uint8_t* bytes, uint64_t size, Progress* progress) {
  constexpr uint64_t kSlice = 64 << 20;
  Sha256 hash;
  for (uint64_t at = 0; at < size; at += kSlice) {
    uint64_t n = std::min(kSlice, size - at);
    hash.update(bytes + at, n);
    progress->advance(static_cast<int64_t>(n));
  }
  return hash.hex_digest();
}

void inspect(const InspectArgs& args) {
  Checkpoint ckpt = Checkpoint::open(args.path);
  std::vector<std::string> names = ckpt.names();

  uint64_t parameters = 0, total_bytes = 0;
  std::map<std::string, uint64_t> bytes_by_dtype;
  nlohmann::json metadata = nlohmann::json::object();
  for (const auto& name : names) {
    auto file = ckpt.file_of(name);  // opens and validates every shard once
    for (const auto& [k, v] : file->metadata()) metadata[k] = v;
    const TensorInfo& info = *file->header().find(name);
    parameters += info.numel();
    total_bytes += info.nbytes();
    bytes_by_dtype[dtype_name(info.dtype)] += info.nbytes();
  }

  nlohmann::json entries = nlohmann::json::array();
  if (args.verbose || args.checksum) {
    ProgressOptions options;
    options.unit = "B";
    options.quiet = !args.checksum;
    Progress progress("checksum", static_cast<int64_t>(total_bytes), options);
    for (const auto& name : names) {
      auto file = ckpt.file_of(name);
      const TensorInfo& info = *file->header().find(name);
      nlohmann::json entry = {{"name", name}, {"dtype", dtype_name(info.dtype)}, {"shape", info.shape}};
      if (ckpt.sharded()) entry["file"] = file->path().substr(file->path().find_last_of('/') + 1);
      if (args.checksum) entry["sha256"] = tensor_sha256(file->bytes(info), info.nbytes(), &progress);
      entries.push_back(std::move(entry));
    }
    progress.finish();
  }

  if (args.json) {
    nlohmann::json out = {{"path", args.path},        {"files", ckpt.files()},
                          {"tensors", names.size()},  {"parameters", parameters},
                          {"bytes", total_bytes},     {"bytes_by_dtype", bytes_by_dtype},
                          {"metadata", metadata}};
    if (args.verbose || args.checksum) out["entries"] = entries;
    std::printf("%s\n", out.dump(2).c_str());
    return;
  }
  std::printf("%s: %zu tensors, %llu parameters, %llu bytes in %zu file(s)\n", args.path.c_str(), names.size(),
              static_cast<unsigned long long>(parameters), static_cast<unsigned long long>(total_bytes),
              ckpt.files().size());
  for (const auto& [dtype, bytes] : bytes_by_dtype) {
    std::printf("  %-5s %llu bytes\n", dtype.c_str(), static_cast<unsigned long long>(bytes));
  }
  for (const auto& [k, v] : metadata.items()) std::printf("  metadata %s = %s\n", k.c_str(), v.dump().c_str());
  for (const auto& e : entries) {
    std::printf("  %-60s %-5s %-20s %s\n", e["name"].get<std::string>().c_str(), e["dtype"].get<std::string>().c_str(),
                shape_text(e["shape"].get<std::vector<int64_t>>()).c_str(),
                e.contains("sha256") ? e["sha256"].get<std::string>().c_str() : "");
  }
}

void setup(CLI::App& root) {
  auto* weights = root.add_subcommand("weights", "Inspect safetensors weights and checkpoints");
  weights->require_subcommand(1);
  auto* cmd = weights->add_subcommand("inspect", "List the tensors of a .safetensors file or checkpoint directory");
  auto args = std::make_shared<InspectArgs>();
  cmd->add_option("PATH", args->path, "a .safetensors file, a directory with model.safetensors, or a sharded index")
      ->required();
  cmd->add_flag("--json", args->json, "print one JSON document on stdout");
  cmd->add_flag("--verbose,-v", args->verbose, "list every tensor with dtype and shape");
  cmd->add_flag("--checksum", args->checksum, "add the SHA-256 of each tensor's bytes (implies the list)");
  cmd->callback([args] { inspect(*args); });
}

}  // namespace

SENSVLA_COMMAND("weights", setup);

}  // namespace sensvla::cli

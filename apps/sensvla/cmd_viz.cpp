// `sensvla viz --checkpoint DIR --data DIR (--sample ID | --time SEQ:T |
// --sequence SEQ) --out FILE.png [--json]`: the qualitative pictures of
// SPEC §7 (eval/qualitative.h). With --sample or --time, the BEV of the
// fused cloud with the true (green) and predicted (red) 2 s ego paths beside
// the two camera views; with --sequence, prediction-vs-truth traces of the
// six action components over the whole sequence. The PNG is written
// atomically, after everything else has succeeded.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>

#include "command.h"
#include "core/device.h"
#include "core/error.h"
#include "eval/qualitative.h"

namespace sensvla::cli {
namespace {

struct VizArgs {
  std::string checkpoint, data, split, out, sample, time, sequence, device = "cpu";
  int step = 0, every = 1;
  bool allow_other_data = false, json = false, quiet = false;
};

void print_sample(const nlohmann::json& r) {
  std::printf("%s: %s (%s split) t = %.2f s, model %s, %zu points; path error FDE %.3f m, ADE %.3f m; %dx%d px\n",
              r["out"].get<std::string>().c_str(), r["sample"].get<std::string>().c_str(),
              r["split"].get<std::string>().c_str(), r["t_s"].get<double>(), r["model"].get<std::string>().c_str(),
              r["points"].get<size_t>(), r["fde_m"].get<double>(), r["ade_m"].get<double>(), r["width"].get<int>(),
              r["height"].get<int>());
}

void print_sequence(const nlohmann::json& r) {
  std::printf("%s: %s, model %s, %zu samples, horizon step %d; RMSE", r["out"].get<std::string>().c_str(),
              r["sequence"].get<std::string>().c_str(), r["model"].get<std::string>().c_str(),
              r["samples"].get<size_t>(), r["step"].get<int>());
  for (const auto& [k, v] : r["rmse"].items()) std::printf(" %s %.4g", k.c_str(), v.get<double>());
  std::printf("\n");
}

void run_viz(const VizArgs& a) {
  (void)parse_device(a.device);  // refused before any work
  const int modes = !a.sample.empty() + !a.time.empty() + !a.sequence.empty();
  if (modes != 1) throw_bad_input("viz: give exactly one of --sample, --time or --sequence");
  eval::VizOptions o;
  o.checkpoint_dir = a.checkpoint;
  o.data_dir = a.data;
  o.split_file = a.split;
  o.device = a.device;
  o.allow_other_data = a.allow_other_data;
  o.quiet = a.quiet || a.json;
  eval::VizSession session(o);
  nlohmann::json r;
  if (!a.sequence.empty()) {
    r = eval::render_sequence_png(session, session.find_sequence(a.sequence), a.out, a.step, a.every);
  } else {
    r = eval::render_sample_png(session, a.sample.empty() ? session.find_time(a.time) : session.find_sample(a.sample),
                                a.out);
  }
  if (a.json) {
    std::printf("%s\n", r.dump(2).c_str());
  } else if (!a.sequence.empty()) {
    print_sequence(r);
  } else {
    print_sample(r);
  }
}

void setup(CLI::App& root) {
  auto a = std::make_shared<VizArgs>();
  auto* cmd =
      root.add_subcommand("viz", "Pictures of a policy's predictions: BEV with paths and views, or sequence traces");
  cmd->add_option("--checkpoint", a->checkpoint, "policy checkpoint directory (a run's best/, last/ or step-N/)")
      ->required();
  cmd->add_option("--data", a->data, "dataset directory of .mcap recordings")->required();
  cmd->add_option("--split", a->split,
                  "split file {\"train\": [...], \"val\": [...]} (default: the checkpoint's hash split)");
  cmd->add_option("--sample", a->sample, "sample id SEQUENCE@T0_NS, or an index into the validation split's samples");
  cmd->add_option("--time", a->time, "SEQUENCE:SECONDS from the sequence's first command tick (nearest usable sample)");
  cmd->add_option("--sequence", a->sequence, "traces of the six action components over this whole sequence");
  cmd->add_option("--step", a->step, "--sequence: horizon step plotted, 0..A-1 (default 0, the first predicted step)");
  cmd->add_option("--every", a->every, "--sequence: run the policy at every N-th usable tick (default 1)");
  cmd->add_option("--out", a->out, "PNG file to write")->required();
  cmd->add_option("--device", a->device, "cpu, cuda or cuda:N (default cpu)");
  cmd->add_flag("--allow-other-data", a->allow_other_data,
                "draw even when the data's training statistics differ from the checkpoint's");
  cmd->add_flag("--quiet", a->quiet, "no progress bar");
  cmd->add_flag("--json", a->json, "print one JSON document on stdout");
  cmd->callback([a] { run_viz(*a); });
}

SENSVLA_COMMAND("viz", setup);

}  // namespace
}  // namespace sensvla::cli

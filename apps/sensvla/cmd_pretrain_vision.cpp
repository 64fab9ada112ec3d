// `sensvla pretrain-vision --data DIR --vlm VLM_DIR --out VLM_DIR2 [--steps N]
//   [--batch N] [--lr X] [--seed S] [--split FILE] [--resume] [--json]`:
// trains the Qwen3-VL vision tower on the simulator's camera labels and
// writes a complete Hugging Face directory with the trained visual.*
// weights (vlm/vision_pretrain.h, docs/vlm.md "Vision pretraining").
#include <cstdio>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "command.h"
#include "flag_text.h"
#include "vlm/vision_pretrain.h"

namespace sensvla::cli {
namespace {

// Numbers are taken as text (flag_text.h).
struct VisionArgs {
  vlm::PretrainVisionOptions options;
  std::string steps, batch, lr, seed, stride, max_pixels, val_frames, checkpoint_every, threads;
  bool json = false;
};

void run(VisionArgs& a) {
  vlm::PretrainVisionOptions& o = a.options;
  o.steps = flag_int(a.steps, "--steps", o.steps);
  o.batch = flag_int(a.batch, "--batch", o.batch);
  o.lr = flag_real(a.lr, "--lr", o.lr);
  o.seed = flag_seed(a.seed, "--seed");
  o.frame_stride = flag_int(a.stride, "--frame-stride", o.frame_stride);
  o.max_pixels = flag_int(a.max_pixels, "--max-pixels", o.max_pixels);
  o.val_frames = flag_int(a.val_frames, "--val-frames", o.val_frames);
  o.checkpoint_every = flag_int(a.checkpoint_every, "--checkpoint-every", o.checkpoint_every);
  o.threads = static_cast<int>(flag_int(a.threads, "--threads", 0));
  o.quiet = o.quiet || a.json;
  const nlohmann::json s = vlm::pretrain_vision(o);
  if (a.json) return void(std::printf("%s\n", s.dump(2).c_str()));
  std::printf("%s: vision tower after %lld steps of %lld frames, loss %.3f -> %.3f, %.0f s\n", o.out_dir.c_str(),
              static_cast<long long>(o.steps), static_cast<long long>(o.batch), s["loss"]["first"].get<double>(),
              s["loss"]["last"].get<double>(), s["seconds"]["total"].get<double>());
  std::printf("validation (%lld frames): token mIoU %.3f (as loaded %.3f), depth MAE %s m\n",
              static_cast<long long>(s["val"]["frames"].get<int64_t>()), s["val"]["mean_iou"].get<double>(),
              s["val_before"]["mean_iou"].get<double>(), s["val"]["depth_mae_m"].dump().c_str());
}

void setup(CLI::App& root) {
  auto a = std::make_shared<VisionArgs>();
  auto* cmd = root.add_subcommand("pretrain-vision", "Pretrain the Qwen3-VL vision tower on the simulator's camera labels");
  cmd->add_option("--data", a->options.data_dir, "dataset directory recorded with `simulate --camera-labels`")->required();
  cmd->add_option("--vlm", a->options.vlm_dir, "Qwen3-VL Hugging Face directory to start from")->required();
  cmd->add_option("--out", a->options.out_dir, "Hugging Face directory to write (trained visual.*, the rest copied)")->required();
  cmd->add_option("--split", a->options.split_file, "split file {\"train\", \"val\", \"test\"} (default: hash split)");
  cmd->add_option("--steps", a->steps, "optimizer steps (default 200)");
  cmd->add_option("--batch", a->batch, "frames per step (default 8)");
  cmd->add_option("--lr", a->lr, "peak learning rate (default 5e-4; warm-up, then cosine decay)");
  cmd->add_option("--seed", a->seed, "seed of the head and the frame order (default 0)");
  cmd->add_option("--frame-stride", a->stride, "use every N-th labelled frame of each camera (default 3)");
  cmd->add_option("--max-pixels", a->max_pixels, "pixel budget per view (default 448*448, as vlm.image_max_pixels)");
  cmd->add_option("--val-frames", a->val_frames, "validation frames, spread over the val split (default 200)");
  cmd->add_option("--checkpoint-every", a->checkpoint_every, "training state to OUT.checkpoint/ every N steps (default 50; 0: never)");
  cmd->add_option("--threads", a->threads, "torch intra-op threads (default: LibTorch's)");
  cmd->add_flag("--resume", a->options.resume, "continue from OUT.checkpoint/ (same options)");
  cmd->add_flag("--quiet", a->options.quiet, "no progress bar");
  cmd->add_flag("--json", a->json, "print one JSON summary on stdout (the content of metrics.json)");
  cmd->callback([a] { run(*a); });
}

SENSVLA_COMMAND("pretrain-vision", setup);

}  // namespace
}  // namespace sensvla::cli

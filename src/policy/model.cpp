// PolicyModel: hyper-parameters from Config, modules in the constructor,
// then encode (once per observation) -> expert solve.
#include "policy/model.h"

#include <torch/cuda.h>

#include <algorithm>

#include "core/error.h"
#include "lidar/encoder_io.h"
#include "vlm/lora.h"

namespace sensvla::policy {

ModelKind parse_model_kind(const std::string& name) {
  if (name == "sensvla") return ModelKind::SensVLA;
  if (name == "baseline") return ModelKind::Baseline;
  throw_bad_input("model: '" + name + "': expected sensvla or baseline");
}

const char* model_kind_name(ModelKind kind) { return kind == ModelKind::SensVLA ? "sensvla" : "baseline"; }

void strip_views(vlm::BackboneInput& input, int64_t vision_start, int64_t vision_end) {
  for (auto& ids : input.ids) {
    std::vector<int64_t> kept;
    bool inside = false;
    for (int64_t id : ids) {
      if (id == vision_start) inside = true;
      if (!inside) kept.push_back(id);
      if (id == vision_end) inside = false;
    }
    ids = std::move(kept);
  }
  input.pixel_values = torch::Tensor();
  input.grids.clear();
}

void apply_ablation(ModelInput& input, const Ablation& a, const vlm::Qwen3VLConfig& c) {
  const int64_t b = input.batch();
  auto all_false = [&] { return torch::zeros({b}, torch::kBool); };
  if (a.no_cam) strip_views(input.vlm, c.vision_start_token_id, c.vision_end_token_id);
  if (a.no_bev) input.bev_present = all_false();
  if (a.no_state_hist) input.history_present = all_false();
}

namespace {
std::vector<CrossSource> expert_sources(const ExpertConfig& c, ModelKind kind) {
  std::vector<CrossSource> s;
  // The baseline keeps the layer count and order; its BEV layers read the VLM context.
  for (const auto& name : c.cross_sources)
    s.push_back(kind == ModelKind::Baseline ? CrossSource::Vlm : parse_cross_source(name));
  return s;
}

// Times one stage into `timers` (if any). On CUDA it waits for the queued
// kernels first, otherwise a stage would only measure its launch.
class StageScope {
 public:
  StageScope(StageTimes* timers, const char* name, const torch::Device& device)
      : timers_(timers), name_(name), device_(device) {}
  ~StageScope() {
    if (!timers_) return;
    if (device_.is_cuda()) torch::cuda::synchronize();
    timers_->add(name_, watch_.seconds());
  }
  StageScope(const StageScope&) = delete;
  StageScope& operator=(const StageScope&) = delete;

 private:
  StageTimes* timers_;
  const char* name_;
  torch::Device device_;
  Stopwatch watch_;
};

// [B] bool presence -> [B, T] key mask (undefined stays undefined).
torch::Tensor token_mask(const torch::Tensor& present, int64_t b, int64_t t, const torch::Device& device) {
  if (!present.defined()) return {};
  TORCH_CHECK(present.dim() == 1 && present.size(0) == b, "presence mask: expected [", b, "], found ", present.sizes());
  return present.to(device, torch::kBool).view({b, 1}).expand({b, t});
}
}  // namespace

namespace {
// The BEV encoder was trained on one grid; the policy's config must be it.
void check_lidar_grid(const LidarConfig& policy, const LidarConfig& encoder) {
  Config a, b;
  a.lidar = policy;
  b.lidar = encoder;
  const std::string diff = config_difference(a, b, "policy", "encoder");
  if (!diff.empty()) {
    throw_bad_input("config: section 'lidar' differs from the BEV encoder's own config.json (" + diff +
                    "): expected the grid the encoder was trained on");
  }
}
}  // namespace

PolicyModelImpl::PolicyModelImpl(const Config& c, ModelKind kind_, vlm::Qwen3VL vlm_,
                                 lidar::PointPillarsEncoder bev_encoder_)
    : config(c), kind(kind_) {
  vlm = register_module("vlm", std::move(vlm_));
  vlm::apply_lora(*vlm, vlm::lora_spec_from_config(c.vlm, vlm->n_layers()));
  const int64_t w = c.expert.width;
  context_proj = register_module("context_proj", torch::nn::Linear(vlm->config.text.hidden_size, w));
  history = register_module("history", StateHistoryEncoder(c.history, c.data.history_length, w, c.expert.heads));
  expert = register_module("expert", ActionExpert(c.expert, expert_sources(c.expert, kind), c.data.chunk_length));
  // Our modules are built on the CPU in float32; the VLM already sits on its device.
  auto device = vlm->options.device;
  context_proj->to(device);
  history->to(device);
  expert->to(device);
  if (kind == ModelKind::SensVLA) {
    if (!bev_encoder_) throw_bad_input("model 'sensvla': no BEV encoder given (state.json key 'bev_encoder')");
    check_lidar_grid(c.lidar, bev_encoder_->config());
    bev_encoder = register_module("bev_encoder", std::move(bev_encoder_));
    bev_encoder->to(device);
    bev_encoder->freeze();
    pillariser = std::make_shared<lidar::Pillariser>(c.lidar);
    bev_tokenizer =
        register_module("bev_tokenizer", lidar::BevTokenizer(bev_encoder->shape(), c.bev, w, c.expert.heads));
    bev_tokenizer->to(device);
  }
}

ExpertContext PolicyModelImpl::encode(const ModelInput& in, StageTimes* timers) {
  ExpertContext ctx = encode_context(in, timers);
  if (kind != ModelKind::SensVLA) return ctx;  // the baseline never looks at the cloud
  const int64_t b = in.batch();
  const auto dev = device();
  StageScope scope(timers, "bev", dev);
  torch::Tensor map;  // [B, C_B, H, W]
  if (in.bev_map.defined()) {
    TORCH_CHECK(in.bev_map.dim() == 4 && in.bev_map.size(0) == b, "model input: bev_map must be [", b,
                ", C_B, H, W], found ", in.bev_map.sizes());
    map = in.bev_map.to(dev, torch::kFloat32);
  } else {
    TORCH_CHECK(in.points.defined() && in.points.dim() == 2 && in.points.size(1) == lidar::kPointDims,
                "model input: sensvla needs points [N, 5]");
    torch::NoGradGuard frozen;
    auto batch_index = in.point_batch.defined()
                           ? in.point_batch.to(dev)
                           : torch::zeros({in.points.size(0)}, torch::TensorOptions(dev).dtype(torch::kInt64));
    map = bev_encoder(pillariser->run(in.points.to(dev, torch::kFloat32), batch_index, b));
  }
  std::optional<torch::Tensor> keep;
  if (in.bev_keep.defined()) keep = in.bev_keep.to(dev, torch::kBool);
  ctx.bev = bev_tokenizer(map, keep);  // [B, Tb, W]
  auto mask = token_mask(in.bev_present, b, ctx.bev.size(1), dev);
  // Dropped tokens are zero vectors; masking them keeps them out of the softmax too.
  if (keep) mask = mask.defined() ? mask.logical_and(*keep) : *keep;
  ctx.bev_mask = mask;
  return ctx;
}

ExpertContext PolicyModelImpl::encode_context(const ModelInput& in, StageTimes* timers) {
  const int64_t b = in.batch();
  const auto dev = device();
  ExpertContext ctx;
  {
    StageScope scope(timers, "vlm", dev);
    auto out = vlm(in.vlm);
    ctx.context = context_proj(out.hidden.to(torch::kFloat32));  // [B, Tv, W]
    ctx.context_mask = out.mask;
  }
  {
    StageScope scope(timers, "history", dev);
    TORCH_CHECK(in.history.defined() && in.history.size(0) == b, "model input: history must be [", b, ", L, 20]");
    auto h = history(in.history.to(dev, torch::kFloat32),
                     in.history_keep.defined() ? in.history_keep.to(dev) : in.history_keep);  // [B, Th, W]
    auto hmask = token_mask(in.history_present, b, h.size(1), dev);
    if (!hmask.defined()) hmask = torch::ones({b, h.size(1)}, torch::TensorOptions(dev).dtype(torch::kBool));
    ctx.context_mask = torch::cat({ctx.context_mask, hmask}, 1);
    ctx.context = torch::cat({ctx.context, h}, 1);
  }
  return ctx;
}

torch::Tensor PolicyModelImpl::solve(const ExpertContext& context, const torch::Tensor& noise) {
  auto cache = expert->prepare(context);
  auto field = [&](const torch::Tensor& x, const torch::Tensor& t) { return expert->forward(x, t, cache); };
  return integrate(field, noise.to(device(), torch::kFloat32), parse_solver(config.flow.solver), config.flow.steps);
}

torch::Tensor PolicyModelImpl::sample(const ModelInput& input, const torch::Tensor& noise, StageTimes* timers) {
  auto context = encode(input, timers);
  StageScope scope(timers, "expert", device());
  return solve(context, noise);
}

torch::Tensor PolicyModelImpl::solve(const ExpertContext& context, const torch::Tensor& noise,
                                     const FlowGuidance& guidance) {
  auto cache = expert->prepare(context);
  auto field = [&](const torch::Tensor& x, const torch::Tensor& t) { return expert->forward(x, t, cache); };
  return integrate_guided(field, noise.to(device(), torch::kFloat32), parse_solver(config.flow.solver),
                          config.flow.steps, guidance);
}

torch::Tensor PolicyModelImpl::sample(const ModelInput& input, const torch::Tensor& noise,
                                      const FlowGuidance& guidance, StageTimes* timers) {
  auto context = encode(input, timers);
  StageScope scope(timers, "expert", device());
  return solve(context, noise, guidance);
}

torch::Tensor PolicyModelImpl::loss(const ModelInput& input, const torch::Tensor& actions,
                                    std::optional<at::Generator> generator) {
  return loss(input, make_flow_targets(actions.to(device(), torch::kFloat32), config.flow.beta_a, config.flow.beta_b,
                                       generator));
}

torch::Tensor PolicyModelImpl::loss(const ModelInput& input, const FlowTargets& targets) {
  auto context = encode(input);
  auto v = expert->forward(targets.x_t.to(device()), targets.t.to(device()), expert->prepare(context));
  return flow_loss(v, targets.u.to(device()), config.flow.loss_weights);
}

std::vector<std::pair<std::string, torch::Tensor>> PolicyModelImpl::policy_parameters() {
  std::vector<std::pair<std::string, torch::Tensor>> out;
  for (const auto& p : named_parameters(true)) {
    const std::string& name = p.key();
    if (name.rfind("vlm.", 0) == 0 && !vlm::Qwen3VLImpl::owned_elsewhere(name.substr(4))) continue;  // frozen base
    if (name.rfind("bev_encoder.", 0) == 0) continue;                                                // frozen
    out.emplace_back(name, p.value());
  }
  return out;
}

PolicyModel build_policy_model(const Config& config, ModelKind kind, const torch::Device& device,
                               const std::string& vlm_dir, const std::string& bev_dir) {
  std::string dir = vlm_dir.empty() ? config.vlm.checkpoint : vlm_dir;
  if (dir.empty()) throw_bad_input("config: key 'vlm.checkpoint': empty, expected a Qwen3-VL checkpoint directory");
  auto options = vlm::options_from_config(config.vlm);
  options.device = device;
  // bf16 backbone on CUDA when the recipe asks for it; CPU stays float32.
  options.dtype = device.is_cuda() && config.train.bf16 ? torch::kBFloat16 : torch::kFloat32;
  options.seed = static_cast<uint64_t>(config.train.seed);
  auto loaded = vlm::load_qwen3vl(dir, options);
  lidar::PointPillarsEncoder encoder{nullptr};
  if (kind == ModelKind::SensVLA) {
    if (bev_dir.empty()) throw_bad_input("model 'sensvla': no BEV encoder directory given");
    encoder = lidar::load_encoder(bev_dir, /*frozen=*/true).encoder;
  }
  torch::manual_seed(static_cast<uint64_t>(config.train.seed));
  PolicyModel model(config, kind, loaded.model, encoder);
  model->bev_encoder_dir = bev_dir;
  return model;
}

}  // namespace sensvla::policy

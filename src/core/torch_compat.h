// The one place where LibTorch 1.13 (Debian, CPU) and 2.x (GPU machines)
// differ for this project. Code elsewhere calls compat:: and never checks
// TORCH_VERSION_* itself.
#pragma once

#include <functional>
#include <optional>
#include <sstream>
#include <string>
#include <type_traits>

#include <ATen/autocast_mode.h>
#include <torch/torch.h>
#include <torch/version.h>

#if TORCH_VERSION_MAJOR >= 2
#define SENSVLA_TORCH2 1
#else
#define SENSVLA_TORCH2 0
#endif
// LibTorch 2.4 replaced the per-backend autocast calls by ones taking a device type.
#if TORCH_VERSION_MAJOR > 2 || (TORCH_VERSION_MAJOR == 2 && TORCH_VERSION_MINOR >= 4)
#define SENSVLA_AUTOCAST_BY_DEVICE 1
#else
#define SENSVLA_AUTOCAST_BY_DEVICE 0
#endif

namespace sensvla::compat {

constexpr bool kHasFusedAttention = SENSVLA_TORCH2;

// Reference attention: softmax(q k^T * scale + mask) v in float32
// accumulation. Shapes: q [B, H, Tq, Dh], k/v [B, H, Tk, Dh]; mask is
// boolean (true = attend) or additive, broadcastable to [B, H, Tq, Tk].
// Kept beside the fused path as its algorithmic reference.
inline torch::Tensor plain_attention(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v,
                                     const std::optional<torch::Tensor>& mask, bool causal, double scale) {
  // (Under autocast the matmul returns bf16; the scores and softmax stay float32.)
  auto scores = torch::matmul(q.to(torch::kFloat32), k.to(torch::kFloat32).transpose(-2, -1)).to(torch::kFloat32) * scale;
  // Masked scores get the lowest finite float, not -inf: a row whose keys
  // are all masked (a padding query) then has a finite softmax and finite
  // gradients, and is zeroed below so it attends nothing. With -inf its
  // softmax is NaN, and so is every gradient flowing back through it.
  const float lowest = std::numeric_limits<float>::lowest();
  torch::Tensor allowed;  // bool, broadcastable to scores; undefined = everything allowed
  if (causal) {
    int64_t tq = q.size(-2), tk = k.size(-2);
    // Query i sees keys up to i + (tk - tq): the usual alignment for a
    // query block at the end of the key sequence.
    allowed = torch::ones({tq, tk}, q.options().dtype(torch::kBool)).tril(tk - tq);
  }
  if (mask.has_value()) {
    if (mask->scalar_type() == torch::kBool) {
      allowed = allowed.defined() ? allowed.logical_and(*mask) : *mask;
    } else {
      scores = scores + mask->to(torch::kFloat32);
    }
  }
  if (allowed.defined()) scores = scores.masked_fill(allowed.logical_not(), lowest);
  auto probs = torch::softmax(scores, -1);
  // Rows with no allowed key attend nothing.
  if (allowed.defined()) probs = probs * allowed.any(-1, /*keepdim=*/true).to(torch::kFloat32);
  // An additive mask of -inf over a whole row still gives NaN: define it as zero.
  if (mask.has_value() && mask->scalar_type() != torch::kBool) probs = torch::nan_to_num(probs, 0.0);
  return torch::matmul(probs, v.to(torch::kFloat32)).to(q.scalar_type());
}

// Attention through the fused kernel where LibTorch has it
// (flash / memory-efficient on CUDA), the plain path otherwise.
inline torch::Tensor attention(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v,
                               const std::optional<torch::Tensor>& mask, bool causal, double scale) {
#if SENSVLA_TORCH2
  if (!(causal && mask.has_value())) {
    std::optional<torch::Tensor> m = mask;
    if (causal && q.size(-2) != k.size(-2)) return plain_attention(q, k, v, mask, causal, scale);
    return at::scaled_dot_product_attention(q, k, v, m, 0.0, causal, scale);
  }
#endif
  return plain_attention(q, k, v, mask, causal, scale);
}

// Mixed precision for the scope of the guard: eligible ops (matmul, linear,
// convolution, ...) run in `dtype` on `device`'s backend while parameters
// stay float32 (the master weights); others run in float32. Disabled
// (`enabled` false, or a backend without autocast) it changes nothing.
// Restores the previous state and clears the cast cache on exit, like
// torch.autocast does.
class AutocastGuard {
 public:
  AutocastGuard(const torch::Device& device, bool enabled, torch::ScalarType dtype = torch::kBFloat16)
      : type_(device.type()) {
    active_ = enabled && (type_ == torch::kCPU || type_ == torch::kCUDA);
    if (!active_) return;
    previous_enabled_ = is_enabled(type_);
    previous_dtype_ = get_dtype(type_);
    set_enabled(type_, true);
    set_dtype(type_, dtype);
    at::autocast::increment_nesting();
  }
  ~AutocastGuard() {
    if (!active_) return;
    if (at::autocast::decrement_nesting() == 0) at::autocast::clear_cache();
    set_enabled(type_, previous_enabled_);
    set_dtype(type_, previous_dtype_);
  }
  AutocastGuard(const AutocastGuard&) = delete;
  AutocastGuard& operator=(const AutocastGuard&) = delete;

  static bool is_enabled(torch::DeviceType type) {
#if SENSVLA_AUTOCAST_BY_DEVICE
    return at::autocast::is_autocast_enabled(type);
#else
    return type == torch::kCPU ? at::autocast::is_cpu_enabled() : at::autocast::is_enabled();
#endif
  }

 private:
  static void set_enabled(torch::DeviceType type, bool on) {
#if SENSVLA_AUTOCAST_BY_DEVICE
    at::autocast::set_autocast_enabled(type, on);
#else
    if (type == torch::kCPU) at::autocast::set_cpu_enabled(on); else at::autocast::set_enabled(on);
#endif
  }
  static torch::ScalarType get_dtype(torch::DeviceType type) {
#if SENSVLA_AUTOCAST_BY_DEVICE
    return at::autocast::get_autocast_dtype(type);
#else
    return type == torch::kCPU ? at::autocast::get_autocast_cpu_dtype() : at::autocast::get_autocast_gpu_dtype();
#endif
  }
  static void set_dtype(torch::DeviceType type, torch::ScalarType dtype) {
#if SENSVLA_AUTOCAST_BY_DEVICE
    at::autocast::set_autocast_dtype(type, dtype);
#else
    if (type == torch::kCPU) at::autocast::set_autocast_cpu_dtype(dtype); else at::autocast::set_autocast_gpu_dtype(dtype);
#endif
  }

  torch::DeviceType type_;
  bool active_ = false;
  bool previous_enabled_ = false;
  torch::ScalarType previous_dtype_ = torch::kBFloat16;
};

// torch::nn::LayerNorm with its input cast to the weight's dtype first.
// Under CPU autocast LibTorch 1.13 hands bf16 activations (from a matmul) to
// layer_norm with float32 weights, which its CPU kernel rejects; CUDA
// autocast runs layer_norm in float32 anyway. Same parameters and names.
struct LayerNormImpl : torch::nn::LayerNormImpl {
  using torch::nn::LayerNormImpl::LayerNormImpl;
  torch::Tensor forward(const torch::Tensor& x) { return torch::nn::LayerNormImpl::forward(x.to(weight.scalar_type())); }
};
TORCH_MODULE(LayerNorm);

// The key of parameter `p` in a torch::optim optimizer's state() map: the
// address of its TensorImpl, as text in LibTorch 1.13 and as a pointer in 2.x.
template <class StateMap>
typename StateMap::key_type optimizer_state_key(const StateMap&, const torch::Tensor& p) {
  if constexpr (std::is_same_v<typename StateMap::key_type, std::string>) {
    // What 1.13's c10::guts::to_string wrote: the pointer through an ostream.
    std::ostringstream key;
    key << p.unsafeGetTensorImpl();
    return key.str();
  } else {
    return p.unsafeGetTensorImpl();
  }
}

// Sends LibTorch's warnings (TORCH_WARN, TORCH_WARN_ONCE) raised on the
// calling thread to `sink` instead of glog's stderr lines, for as long as
// the object lives. The handler interface changed in LibTorch 2.0.
class WarningRedirect : public c10::WarningHandler {
 public:
  explicit WarningRedirect(std::function<void(const std::string&)> sink) : sink_(std::move(sink)) {
#if SENSVLA_TORCH2
    previous_ = c10::WarningUtils::get_warning_handler();
    c10::WarningUtils::set_warning_handler(this);
#else
    previous_ = c10::Warning::get_warning_handler();
    c10::Warning::set_warning_handler(this);
#endif
  }
  ~WarningRedirect() override {
#if SENSVLA_TORCH2
    c10::WarningUtils::set_warning_handler(previous_);
#else
    c10::Warning::set_warning_handler(previous_);
#endif
  }
  WarningRedirect(const WarningRedirect&) = delete;
  WarningRedirect& operator=(const WarningRedirect&) = delete;

#if SENSVLA_TORCH2
  void process(const c10::Warning& warning) override { sink_(warning.msg()); }
#else
  void process(const c10::SourceLocation&, const std::string& msg, const bool) override { sink_(msg); }
#endif

 private:
  std::function<void(const std::string&)> sink_;
  c10::WarningHandler* previous_ = nullptr;
};

}  // namespace sensvla::compat

// c10d process group for data-parallel training (see distributed.h).
#include "train/distributed.h"

#include <cstdlib>

#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>
#ifdef USE_C10D_NCCL
#include <torch/csrc/distributed/c10d/ProcessGroupNCCL.hpp>
#endif
#include <torch/torch.h>

#include "core/error.h"

namespace sensvla::train {
namespace {

int env_int(const char* name, int fallback, int min, int max) {
  const char* v = std::getenv(name);
  if (v == nullptr || *v == '\0') return fallback;
  char* end = nullptr;
  long value = std::strtol(v, &end, 10);
  if (*end != '\0' || value < min || value > max)
    throw_bad_input(std::string("environment variable ") + name + "='" + v + "': expected an integer in " +
                    std::to_string(min) + ".." + std::to_string(max));
  return static_cast<int>(value);
}

}  // namespace

DistEnv dist_env_from_environment() {
  DistEnv env;
  env.world_size = env_int("WORLD_SIZE", 1, 1, 1 << 16);
  env.rank = env_int("RANK", 0, 0, 1 << 16);
  if (env.rank >= env.world_size)
    throw_bad_input("environment variable RANK=" + std::to_string(env.rank) + " must be below WORLD_SIZE=" +
                    std::to_string(env.world_size));
  if (const char* addr = std::getenv("MASTER_ADDR"); addr != nullptr && *addr != '\0') env.master_addr = addr;
  env.master_port = env_int("MASTER_PORT", 29500, 1, 65535);
  return env;
}

struct DataParallel::Impl {
  c10::intrusive_ptr<c10d::Store> store;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> gloo;
#ifdef USE_C10D_NCCL
  c10::intrusive_ptr<c10d::ProcessGroupNCCL> nccl;
#endif
  template <class F> void run(F&& f) {
#ifdef USE_C10D_NCCL
    if (nccl) return f(*nccl);
#endif
    f(*gloo);
  }
};

DataParallel::DataParallel(const DistEnv& env, torch::Device device, std::chrono::milliseconds timeout)
    : env_(env), device_(device), impl_(std::make_unique<Impl>()) {
  c10d::TCPStoreOptions options;
  options.port = static_cast<uint16_t>(env.master_port);
  options.isServer = env.rank == 0;
  options.numWorkers = static_cast<size_t>(env.world_size);
  options.timeout = timeout;
  try {
    impl_->store = c10::make_intrusive<c10d::TCPStore>(env.master_addr, options);
#ifdef USE_C10D_NCCL
    if (device.is_cuda()) {
      auto nccl_options = c10d::ProcessGroupNCCL::Options::create();
      impl_->nccl = c10::make_intrusive<c10d::ProcessGroupNCCL>(impl_->store, env.rank, env.world_size, nccl_options);
      return;
    }
#endif
    if (device.is_cuda()) throw_bad_input("data-parallel on CUDA needs LibTorch built with NCCL");
    auto gloo_options = c10d::ProcessGroupGloo::Options::create();
    gloo_options->timeout = timeout;
    gloo_options->devices.push_back(c10d::ProcessGroupGloo::createDefaultDevice());
    impl_->gloo = c10::make_intrusive<c10d::ProcessGroupGloo>(impl_->store, env.rank, env.world_size, gloo_options);
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw_bad_input("cannot join the process group at " + env.master_addr + ":" + std::to_string(env.master_port) +
                    " as rank " + std::to_string(env.rank) + " of " + std::to_string(env.world_size) + ": " +
                    e.what());
  }
}

DataParallel::~DataParallel() = default;

const char* DataParallel::backend() const {
#ifdef USE_C10D_NCCL
  if (impl_->nccl) return "nccl";
#endif
  return "gloo";
}

void DataParallel::broadcast(const std::vector<torch::Tensor>& tensors) {
  torch::NoGradGuard no_grad;
  for (const auto& t : tensors) {
    std::vector<torch::Tensor> one{t.detach()};
    impl_->run([&](auto& pg) { pg.broadcast(one)->wait(); });
  }
}

void DataParallel::average_gradients(const std::vector<torch::Tensor>& params, int64_t bucket_bytes) {
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> grads;
  for (const auto& p : params)
    if (p.grad().defined()) grads.push_back(p.mutable_grad());
  const double scale = 1.0 / env_.world_size;
  size_t i = 0;
  while (i < grads.size()) {
    // One bucket: consecutive gradients up to bucket_bytes of fp32.
    size_t j = i;
    int64_t elements = 0;
    do {
      elements += grads[j].numel();
      ++j;
    } while (j < grads.size() && (elements + grads[j].numel()) * 4 <= bucket_bytes);
    std::vector<torch::Tensor> flat_parts;
    for (size_t k = i; k < j; ++k) flat_parts.push_back(grads[k].reshape({-1}).to(torch::kFloat32));
    std::vector<torch::Tensor> bucket{torch::cat(flat_parts)};
    impl_->run([&](auto& pg) { pg.allreduce(bucket)->wait(); });
    bucket[0].mul_(scale);
    int64_t at = 0;
    for (size_t k = i; k < j; ++k) {
      const int64_t n = grads[k].numel();
      grads[k].copy_(bucket[0].narrow(0, at, n).view(grads[k].sizes()));
      at += n;
    }
    i = j;
  }
}

double DataParallel::sum(double value) {
  std::vector<torch::Tensor> t{torch::tensor({value}, torch::TensorOptions().dtype(torch::kFloat64).device(device_))};
  impl_->run([&](auto& pg) { pg.allreduce(t)->wait(); });
  return t[0].item<double>();
}

void DataParallel::barrier() {
  impl_->run([&](auto& pg) { pg.barrier()->wait(); });
}

}  // namespace sensvla::train

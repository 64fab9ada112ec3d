// Data-parallel training over PyTorch's c10d (SPEC §9): the usual torchrun
// environment (RANK, WORLD_SIZE, MASTER_ADDR, MASTER_PORT) starts a process
// group over a TCPStore hosted by rank 0 — Gloo for CPU tensors, NCCL for
// CUDA ones where LibTorch was built with it. Rank 0's parameters are
// broadcast at start; gradients are averaged in flat buckets before every
// optimizer step, so each rank applies the same update.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <torch/types.h>

namespace sensvla::train {

struct DistEnv {
  int rank = 0;
  int world_size = 1;
  std::string master_addr = "127.0.0.1";
  int master_port = 29500;
  bool enabled() const { return world_size > 1; }
};

// Reads the environment; absent WORLD_SIZE means one process. A malformed
// or inconsistent value is a BadInput error naming the variable.
DistEnv dist_env_from_environment();

class DataParallel {
 public:
  // Joins the group (blocks until every rank has connected or `timeout`).
  DataParallel(const DistEnv& env, torch::Device device, std::chrono::milliseconds timeout = std::chrono::minutes(5));
  ~DataParallel();
  DataParallel(const DataParallel&) = delete;
  DataParallel& operator=(const DataParallel&) = delete;

  int rank() const { return env_.rank; }
  int world_size() const { return env_.world_size; }
  const char* backend() const;

  // Every rank's tensors become rank 0's (in place).
  void broadcast(const std::vector<torch::Tensor>& tensors);
  // Gradients of `params` (those defined) are replaced by their mean over
  // ranks; they travel in flat fp32 buckets of about `bucket_bytes`.
  void average_gradients(const std::vector<torch::Tensor>& params, int64_t bucket_bytes = 25 << 20);
  // Sum of a value over ranks (sample counts, loss sums for logging).
  double sum(double value);
  void barrier();

 private:
  struct Impl;
  DistEnv env_;
  torch::Device device_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace sensvla::train

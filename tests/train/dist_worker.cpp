// One rank of the data-parallel test (test_distributed.cpp starts two):
// joins the group from the torchrun environment, checks broadcast,
// gradient averaging over several buckets and the scalar sum against the
// values every rank can compute on its own, and exits 0 only if all agree.
#include <cstdio>

#include <torch/torch.h>

#include "train/distributed.h"

using namespace sensvla::train;

int main() {
  try {
    DistEnv env = dist_env_from_environment();
    DataParallel dp(env, torch::kCPU, std::chrono::seconds(60));
    const int r = dp.rank(), n = dp.world_size();
    // Broadcast: every rank ends with rank 0's values.
    auto w = torch::full({3, 2}, float(r + 1));
    dp.broadcast({w});
    if (!torch::equal(w, torch::full({3, 2}, 1.0f))) return std::fprintf(stderr, "broadcast wrong\n"), 3;
    // Gradients rank-dependent; a 64-byte bucket forces several buckets.
    std::vector<torch::Tensor> params;
    for (int i = 0; i < 5; ++i) {
      auto p = torch::zeros({i + 3}).requires_grad_();
      p.mutable_grad() = torch::arange(i + 3, torch::kFloat32) * float(r + 1) + float(i);
      params.push_back(p);
    }
    params.push_back(torch::zeros({2}).requires_grad_());  // no gradient: skipped
    dp.average_gradients(params, 64);
    const float mean_factor = float(n + 1) / 2.0f;  // mean of (r + 1) over ranks
    for (int i = 0; i < 5; ++i) {
      auto expected = torch::arange(i + 3, torch::kFloat32) * mean_factor + float(i);
      if (!torch::allclose(params[i].grad(), expected)) return std::fprintf(stderr, "gradient %d wrong\n", i), 4;
    }
    if (params[5].grad().defined()) return std::fprintf(stderr, "undefined gradient touched\n"), 5;
    const double total = dp.sum(double(r));
    if (total != double(n * (n - 1) / 2)) return std::fprintf(stderr, "sum wrong: %f\n", total), 6;
    dp.barrier();
    std::printf("rank %d of %d ok (%s)\n", r, n, dp.backend());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rank error: %s\n", e.what());
    return 2;
  }
}

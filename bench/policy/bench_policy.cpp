// bench_policy [--config NAME] [--device cpu|cuda] [--model M] [--repeats N]
// [--guided D] [--json]: the same benchmark as `sensvla bench policy`, as a standalone
// binary for model-only builds (the GPU machine has no `sensvla` CLI).
#include <cstdio>
#include <cstring>
#include <string>

#include "core/error.h"
#include "harness/policy_bench.h"

int main(int argc, char** argv) {
  sensvla::policy::PolicyBenchOptions o;
  bool json = false;
  try {
    for (int i = 1; i < argc; ++i) {
      std::string a = argv[i];
      auto value = [&]() -> std::string {
        if (i + 1 >= argc) sensvla::throw_bad_input(a + ": expected a value");
        return argv[++i];
      };
      if (a == "--config")
        o.config = value();
      else if (a == "--device")
        o.device = value();
      else if (a == "--model")
        o.model = value();
      else if (a == "--repeats")
        o.repeats = std::stoi(value());
      else if (a == "--warmup")
        o.warmup = std::stoi(value());
      else if (a == "--image-size")
        o.image_size = std::stoll(value());
      else if (a == "--points")
        o.points = std::stoll(value());
      else if (a == "--guided")
        o.guided = std::stoi(value());
      else if (a == "--json")
        json = true;
      else if (a == "--help") {
        std::printf(
            "bench_policy [--config NAME] [--device cpu|cuda] [--model sensvla|baseline] [--repeats N] "
            "[--warmup N] [--image-size PX] [--points N] [--guided D] [--json]\n");
        return 0;
      } else {
        sensvla::throw_bad_input("unknown argument '" + a + "'");
      }
    }
    auto r = sensvla::policy::run_policy_bench(o);
    std::printf("%s\n",
                json ? sensvla::policy::policy_bench_json(r).c_str() : sensvla::policy::policy_bench_text(r).c_str());
  } catch (const sensvla::Error& e) {
    std::fprintf(stderr, "bench_policy: %s\n", e.what());
    return e.exit_code();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_policy: %s\n", e.what());
    return 1;
  }
  return 0;
}

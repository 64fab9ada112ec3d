#!/usr/bin/env bash
# Run ON THE GPU MACHINE (through the device tool, carrying build-device/):
# builds the model targets against the machine's PyTorch LibTorch (2.x, CUDA),
# runs the gpu-labelled tests and the GPU benchmarks, and copies the logs and
# JSON results to $OUT. Prepare first with scripts/device/fetch-deps.sh.
#   bash scripts/device/gpu-check.sh
set -uo pipefail
cd "$(dirname "$0")/../.."
OUT=${OUT:-/tmp/sensvla-gpu-out}
mkdir -p "$OUT"
deps=$PWD/build-device/root
export PATH="$deps/usr/bin:$PATH"
export LD_LIBRARY_PATH="$deps/usr/lib/x86_64-linux-gnu:${LD_LIBRARY_PATH:-}"
torch_prefix=$(python3 -c 'import torch;print(torch.utils.cmake_prefix_path)')
{
  nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv
  python3 -c 'import torch;print("torch", torch.__version__, "cuda", torch.version.cuda)'
} >"$OUT/machine.txt" 2>&1

cmake -S . -B build-gpu -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSENSVLA_MODEL_ONLY=ON \
  -DSENSVLA_BUILD_FUZZ=OFF "-DCMAKE_PREFIX_PATH=$torch_prefix;$deps/usr/lib/x86_64-linux-gnu/cmake;$deps/usr/share/cmake" \
  >"$OUT/configure.log" 2>&1 || { tail -40 "$OUT/configure.log"; exit 1; }
cmake --build build-gpu -j "$(nproc)" >"$OUT/build.log" 2>&1 || { grep -m20 -A5 error "$OUT/build.log"; exit 1; }
(cd build-gpu && ctest -L 'gpu|unit' --output-on-failure -j 4) >"$OUT/ctest.log" 2>&1
tail -15 "$OUT/ctest.log"
for bin in $(find build-gpu/bench -maxdepth 2 -type f -name 'bench_*' -perm -u+x | sort); do
  name=$(basename "$bin")
  "$bin" --json >"$OUT/$name.json" 2>"$OUT/$name.err" && echo "bench $name ok" || echo "bench $name FAILED"
done

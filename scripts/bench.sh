#!/usr/bin/env bash
# Runs every benchmark binary of a build (bench/<component>/bench_*) with its
# default, documented workload, and prints their figures. `make bench`.
#   scripts/bench.sh [BUILD_DIR]
set -euo pipefail
build=${1:-build}
status=0
for bin in $(find "$build/bench" -maxdepth 2 -type f -name 'bench_*' -perm -u+x | sort); do
  echo "== $(basename "$bin")"
  "$bin" || status=1
  echo
done
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(free -g | awk '/Mem:/{print $2}') GiB"
exit $status

#!/usr/bin/env bash
# Runs one libFuzzer target for a bounded time from its seed corpus, working
# on a scratch copy so the committed corpus is not modified.
#   run_fuzzer.sh BINARY CORPUS_DIR SECONDS
set -euo pipefail
binary=$1 corpus=$2 seconds=$3
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cp -r "$corpus"/. "$work"/ 2>/dev/null || true
# Crash reproducers land in fuzz-artifacts/ beside the binary.
artifacts="$(dirname "$binary")/fuzz-artifacts"
mkdir -p "$artifacts"
"$binary" -artifact_prefix="$artifacts/" -max_total_time="$seconds" -rss_limit_mb=2048 -max_len=65536 -print_final_stats=1 "$work"

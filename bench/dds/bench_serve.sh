#!/usr/bin/env bash
# The live node's figures (docs/benchmarks.md, "serve"): `sensvla serve`
# + `sensvla bridge --simulate` on the loopback wire for S seconds per
# policy; prints, from serve's --json report, the tick jitter (tick start −
# its 25 Hz schedule, p50/p99/max), late ticks, deadline misses, and the
# latency from the newest sensor message on the wire (its writer's source
# timestamp) to the first /vehicle/command computed from a chunk that saw
# it (p50/p99; the expert's chunks are instant, so this is the wire, the
# inbox's wait for the next tick and the chunk's wait for the tick after).
#
#   bench/dds/bench_serve.sh [SECONDS=20] [POLICY...=expert zero]
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
bin="${SENSVLA:-$root/build/apps/sensvla/sensvla}"
seconds="${1:-20}"; shift || true
policies=("${@:-expert zero}")
domain=190
tmp="$(mktemp -d)"; trap 'rm -rf "$tmp"' EXIT
for policy in ${policies[@]}; do
  "$bin" serve --policy "$policy" --domain $domain --transport loopback --json --duration $((seconds + 15)) \
    >"$tmp/serve.json" 2>"$tmp/serve.err" &
  pid=$!
  "$bin" bridge --simulate --scenario loading --seed 0 --duration "$seconds" --domain $domain \
    --transport loopback --wait-for-node 20 --json >"$tmp/bridge.json" 2>"$tmp/bridge.err"
  kill -INT $pid; wait $pid
  python3 - "$policy" "$tmp/serve.json" "$tmp/bridge.json" <<'PY'
import json, sys
policy, s, b = sys.argv[1], json.load(open(sys.argv[2])), json.load(open(sys.argv[3]))
j, l = s["tick_jitter_ms"], s["sensor_to_command_ms"]
print(f"{policy}: ticks {s['ticks']}, late {s['late_ticks']}, deadline misses {s['deadline_misses']}, "
      f"jitter p50 {j['p50']:.2f} p99 {j['p99']:.2f} max {j['max']:.2f} ms, "
      f"sensor->command p50 {l['p50']:.1f} p99 {l['p99']:.1f} ms, compute p50 {s['compute_ms']['p50']:.3f} ms; "
      f"bridge lateness p50 {b['lateness_ms']['p50']:.2f} p99 {b['lateness_ms']['p99']:.2f} ms, "
      f"{b['messages']} msgs, followed {b['ticks_followed']}/{b['ticks']} ticks")
PY
  domain=$((domain + 1))
done

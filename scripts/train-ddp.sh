#!/usr/bin/env bash
# Data-parallel training on one machine: starts N processes of
# `sensvla train ARGS...` with the torchrun environment (RANK, WORLD_SIZE,
# LOCAL_RANK, MASTER_ADDR, MASTER_PORT); they form a c10d group (Gloo on CPU,
# NCCL on CUDA), each loading its shard of every batch. Rank 0 writes the
# checkpoints and metrics and prints the summary; the other ranks' stdout
# is dropped, their stderr kept. If any rank fails, the others are stopped
# and the script exits with that rank's status.
#
#   scripts/train-ddp.sh 2 --config configs/tiny.toml --data DIR --out RUN ...
#
# Environment: SENSVLA_BIN (default build/apps/sensvla/sensvla),
# MASTER_ADDR (127.0.0.1), MASTER_PORT (29500 + a per-launch offset),
# SENSVLA_DDP_THREADS (torch threads per rank unless ARGS has --threads;
# default cores / N).
set -u
if [ $# -lt 1 ] || [ "$1" = "-h" ] || [ "$1" = "--help" ]; then
  sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//'
  exit 0
fi
n=$1
shift
case "$n" in '' | *[!0-9]*) echo "train-ddp.sh: N must be a positive integer, got '$n'" >&2; exit 2 ;; esac
if [ "$n" -lt 1 ]; then echo "train-ddp.sh: N must be at least 1, got $n" >&2; exit 2; fi
here=$(cd "$(dirname "$0")/.." && pwd)
bin=${SENSVLA_BIN:-$here/build/apps/sensvla/sensvla}
if [ ! -x "$bin" ]; then echo "train-ddp.sh: $bin: not an executable (build first or set SENSVLA_BIN)" >&2; exit 2; fi
export MASTER_ADDR=${MASTER_ADDR:-127.0.0.1}
export MASTER_PORT=${MASTER_PORT:-$((29500 + $$ % 2000))}
export WORLD_SIZE=$n
threads=${SENSVLA_DDP_THREADS:-$(( $(nproc) / n > 0 ? $(nproc) / n : 1 ))}
extra=(--threads "$threads")
for a in "$@"; do case "$a" in --threads | --threads=*) extra=() ;; esac; done

pids=()
for ((r = 0; r < n; r++)); do
  if [ "$r" -eq 0 ]; then
    RANK=$r LOCAL_RANK=$r "$bin" train "${extra[@]}" "$@" &
  else
    RANK=$r LOCAL_RANK=$r "$bin" train "${extra[@]}" "$@" >/dev/null &
  fi
  pids+=($!)
done
stop_all() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done; }
trap 'stop_all; exit 130' INT TERM

# Wait for the first rank to finish; a failure stops the others.
status=0
remaining=$n
while [ "$remaining" -gt 0 ]; do
  wait -n -p done_pid
  rc=$?
  remaining=$((remaining - 1))
  if [ "$rc" -ne 0 ] && [ "$status" -eq 0 ]; then
    status=$rc
    for ((r = 0; r < n; r++)); do
      if [ "${pids[$r]}" = "$done_pid" ]; then echo "train-ddp.sh: rank $r exited with status $rc; stopping the others" >&2; fi
    done
    stop_all
  fi
done
exit "$status"

"""Benchmarks of the Python package against the C++ calls it wraps, measured
in the same run (docs/python.md "Benchmarks"):

  act      Policy.act from Python against Policy::act on the same observation
           in C++ (tiny random checkpoint): the median overhead per call.
  loader   sensvla.data.Dataset + torch DataLoader (batch 8, 2 workers)
           against the C++ data::Loader (batch 8, 2 workers), samples/s over
           one epoch of a simulated dataset.
  env      WheelLoaderEnv.step rate with the expert's commands, with and
           without render() (the RGB array of both views and the BEV) each
           step, steps/s against 25 Hz real time. The simulator renders its
           camera streams either way: the observation holds them.

  PYTHONPATH=python:build/python/python $(bash scripts/venv-path.sh)/bin/python python/bench/bench_python.py
"""
import argparse
import statistics
import tempfile
import time

import numpy as np
import torch

import sensvla
import sensvla.sim
from sensvla import _native
from sensvla.data import Dataset, collate


def bench_act(tmp, n):
    ckpt = _native.testing.write_tiny_checkpoint(tmp + "/tiny", "baseline")
    policy = sensvla.Policy.load(ckpt)
    obs = _native.testing.reference_observation(1, history=10, points=2000)
    for _ in range(3):
        policy.act(obs)
    cpp, py, overhead = [], [], []
    for _ in range(n):  # interleaved, so load changes hit both sides alike
        cpp += _native.testing.time_act(policy._native, 1, 10, 2000, 1)
        start = time.perf_counter()
        policy.act(obs)
        py.append((time.perf_counter() - start) * 1e3)
        overhead.append(py[-1] - _native.last_act_ms())  # the same call less its Policy::act
    c, p, o = statistics.median(cpp), statistics.median(py), statistics.median(overhead)
    print(f"act: Python {p:.3f} ms, C++ alone {c:.3f} ms; overhead of the Python call over its own "
          f"Policy::act {o:.3f} ms (median of {n})")


def bench_loader(tmp, seconds):
    data = tmp + "/data"
    sensvla.sim.simulate(data, 2, seed=5, duration_s=seconds, faults=False, jobs=2)
    ds = Dataset(data, "train")
    start = time.perf_counter()
    batches = _native.cpp_loader_batches(ds._native, batch_size=8, workers=2)
    cpp = sum(len(b["t0_ns"]) for b in batches) / (time.perf_counter() - start)
    loader = torch.utils.data.DataLoader(ds, batch_size=8, num_workers=2, collate_fn=collate)
    start = time.perf_counter()
    n = sum(len(b["t0_ns"]) for b in loader)
    py = n / (time.perf_counter() - start)
    print(f"loader: Dataset+DataLoader {py:.1f} samples/s, C++ Loader {cpp:.1f} samples/s ({n} samples, "
          f"ratio {py / cpp:.2f})")


def bench_env(steps):
    for cameras in (True, False):
        env = sensvla.sim.WheelLoaderEnv(scenario="loading", render_mode="rgb_array" if cameras else None)
        _, info = env.reset(seed=0)
        start = time.perf_counter()
        for _ in range(steps):
            _, _, terminated, truncated, info = env.step(info["expert"])
            if cameras:
                env.render()
            if terminated or truncated:
                _, info = env.reset(seed=1)
        rate = steps / (time.perf_counter() - start)
        label = "step + render()" if cameras else "step alone"
        print(f"env: {label} {rate:.1f} steps/s ({rate / 25:.2f}x real time at 25 Hz)")
        env.close()


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--act-calls", type=int, default=30)
    parser.add_argument("--sim-seconds", type=float, default=20)
    parser.add_argument("--env-steps", type=int, default=250)
    args = parser.parse_args()
    torch.set_num_threads(1)
    with tempfile.TemporaryDirectory() as tmp:
        bench_act(tmp, args.act_calls)
        bench_loader(tmp, args.sim_seconds)
    bench_env(args.env_steps)


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Qwen3-VL forward, ours against transformers (issue 36 benchmark).

Input: two 384x384 views (144 merged tokens each) and a 24-token text prompt
in the chat template, preprocessed once by us (`bench_vlm inputs`) and fed
as the same tensors to both sides; no state token. Timed: the backbone
forward, vision tower + decoder up to the final norm (transformers:
Qwen3VLModel.forward with use_cache=False, no lm_head; ours:
Qwen3VL::forward), on the CPU with the same number of torch threads on both
sides. Each side runs in its own child process (one warm-up, then --repeats
timed runs), in rounds of rotating order. The machine is shared: every run
records the share of the machine's CPU time other processes took meanwhile
(/proc/stat against our own rusage), and the figures are the median and min
of the quiet runs (< --quiet); rounds continue until each side has
--min-quiet of them (or --max-rounds). Peak RSS is the child's ru_maxrss
(os.wait4), load included.

  bench_vlm_hf.py compare --bench build/bench/vlm/bench_vlm [--repeats N]
                  [--repeats-2b N] [--rounds N] [--max-rounds N] [--min-quiet N]
                  [--quiet F] [--layers 14] [--threads 2] [--skip-2b]
                  [--dtypes f32,bf16] [--workdir DIR] [--keep] [--json]
      writes the random checkpoints (tiny: f32, all 4 blocks; 2b: the
      Qwen3-VL-2B shapes in bf16, run truncated to --layers blocks) with
      bench_vlm, runs ours, transformers eager and transformers SDPA per
      preset and dtype, prints the table (ms, ours/theirs, peak RSS) or JSON.
  bench_vlm_hf.py run DIR INPUTS --impl eager|sdpa [--dtype f32|bf16]
                  [--layers N] [--repeats N] [--threads N]
      the transformers side of one measurement (one JSON line).
"""
import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time

DTYPES = {"f32": "float32", "bf16": "bfloat16"}


def machine_busy_ms():
    """Busy CPU time of the whole machine, ms (/proc/stat)."""
    with open("/proc/stat") as f:
        v = [float(x) for x in f.readline().split()[1:9]]
    user, nice, system, idle, iowait, irq, softirq, steal = v
    return (user + nice + system + irq + softirq + steal) * 1e3 / os.sysconf("SC_CLK_TCK")


def cmd_run(a):
    import torch

    torch.set_num_threads(a.threads)
    torch.set_num_interop_threads(1)
    from safetensors.torch import load_file
    from transformers import AutoConfig, Qwen3VLForConditionalGeneration

    dtype = getattr(torch, DTYPES[a.dtype])
    start = time.perf_counter()
    config = AutoConfig.from_pretrained(a.dir)
    if a.layers:
        config.text_config.num_hidden_layers = a.layers  # as transformers truncates: the first N blocks
    model = Qwen3VLForConditionalGeneration.from_pretrained(a.dir, config=config, dtype=dtype,
                                                            attn_implementation=a.impl).eval()
    load_s = time.perf_counter() - start
    x = load_file(a.inputs)
    args = {"input_ids": x["input_ids"][None], "pixel_values": x["pixel_values"].to(dtype),
            "image_grid_thw": x["image_grid_thw"], "use_cache": False,
            "mm_token_type_ids": (x["input_ids"][None] == config.image_token_id).int()}  # as the processor returns
    ms, cpu_ms, foreign = [], [], []
    cores = os.cpu_count()
    with torch.inference_mode():
        tokens = model.model(**args).last_hidden_state.shape[1]  # warm-up
        for _ in range(a.repeats):
            cpu, busy = time.process_time(), machine_busy_ms()
            t = time.perf_counter()
            model.model(**args)
            ms.append((time.perf_counter() - t) * 1e3)
            cpu_ms.append((time.process_time() - cpu) * 1e3)
            # Share of the machine other processes used meanwhile (0 = we ran alone).
            foreign.append(max(0.0, machine_busy_ms() - busy - cpu_ms[-1]) / (ms[-1] * cores))
    print(json.dumps({"side": a.impl, "dtype": a.dtype, "layers": config.text_config.num_hidden_layers,
                      "tokens": tokens, "threads": torch.get_num_threads(), "ms": ms, "cpu_ms": cpu_ms, "foreign": foreign,
                      "median_ms": sorted(ms)[len(ms) // 2], "load_s": load_s,
                      "peak_rss_bytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024}))


def child(argv, env=None):
    """Runs argv to completion; its last stdout line as JSON, plus the
    child's own peak RSS from wait4."""
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        p = subprocess.Popen(argv, stdout=out, stderr=err, env=env)
        _, status, usage = os.wait4(p.pid, 0)
        p.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        err.seek(0)
        text, errors = out.read().decode(), err.read().decode()
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)}: exit {p.returncode}: {errors.strip()[-2000:]}")
    r = json.loads(text.strip().splitlines()[-1])
    r["child_peak_rss_bytes"] = usage.ru_maxrss * 1024
    return r


def check_call(argv):
    r = subprocess.run(argv, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)}: exit {r.returncode}: {r.stderr.strip()[-2000:]}")


def summary(rs, quiet, min_quiet):
    """One side's figures over its processes `rs`: the runs during which other
    processes used less than `quiet` of the machine when there are at least
    `min_quiet` of them, else every run (flagged)."""
    runs = [(m, f) for r in rs for m, f in zip(r["ms"], r["foreign"])]
    calm = [m for m, f in runs if f < quiet]
    use = sorted(calm if len(calm) >= min_quiet else [m for m, _ in runs])
    out = {"ms": [m for m, _ in runs], "foreign": [f for _, f in runs], "runs": len(runs), "quiet_runs": len(calm),
           "quiet_enough": len(calm) >= min_quiet, "median_ms": use[len(use) // 2], "min_ms": use[0],
           "load_s": sorted(r["load_s"] for r in rs)[len(rs) // 2],
           "child_peak_rss_bytes": max(r["child_peak_rss_bytes"] for r in rs),
           "tokens": rs[0]["tokens"], "layers": rs[0]["layers"], "threads": rs[0]["threads"]}
    if "vision_ms" in rs[0]:
        vision = sorted(m for r in rs for m, f in zip(r["vision_ms"], r["foreign"]) if f < quiet or not calm)
        out["vision_median_ms"] = vision[len(vision) // 2] if vision else None
    return out


def measure(a, preset, ckpt, inputs, dtype, layers, repeats):
    """Rounds of one process per side, the order rotating each round, at least
    --rounds of them and more (up to --max-rounds) until every side has
    --min-quiet timed runs during which other processes used less than
    --quiet of the machine: on a shared machine the figures come from the
    calm spells. Per side: median and min of those runs, largest peak RSS."""
    env = dict(os.environ, OMP_NUM_THREADS=str(a.threads))
    extra = ["--layers", str(layers)] if layers else []
    argv = {
        "ours": [a.bench, "forward", ckpt, "--inputs", inputs, "--dtype", dtype, "--repeats", str(repeats),
                 "--threads", str(a.threads), "--json"] + extra,
    }
    for impl in ("eager", "sdpa"):
        argv[impl] = [sys.executable, os.path.abspath(__file__), "run", ckpt, inputs, "--impl", impl, "--dtype", dtype,
                      "--repeats", str(repeats), "--threads", str(a.threads)] + extra
    sides = list(argv)
    runs = {s: [] for s in sides}

    def calm(side):
        return sum(f < a.quiet for r in runs[side] for f in r["foreign"])

    i = 0
    while i < a.rounds or (i < a.max_rounds and any(calm(s) < a.min_quiet for s in sides)):
        for side in sides[i % 3:] + sides[:i % 3]:
            if i < a.rounds or calm(side) < a.min_quiet:
                runs[side].append(child(argv[side], env))
        i += 1
    out = {"preset": preset, "dtype": dtype, "rounds": i}
    for side in sides:
        out[side] = summary(runs[side], a.quiet, a.min_quiet)
    tokens = {out[s]["tokens"] for s in sides}
    if len(tokens) != 1:
        raise RuntimeError(f"{preset} {dtype}: the sides ran different sequence lengths {sorted(tokens)}")
    out.update(layers=out["ours"]["layers"], tokens=out["ours"]["tokens"],
               ratio_eager=out["ours"]["median_ms"] / out["eager"]["median_ms"],
               ratio_sdpa=out["ours"]["median_ms"] / out["sdpa"]["median_ms"],
               ratio_eager_min=out["ours"]["min_ms"] / out["eager"]["min_ms"],
               ratio_sdpa_min=out["ours"]["min_ms"] / out["sdpa"]["min_ms"])
    return out


def table(results, threads, quiet):
    lines = [f"Qwen3-VL forward, 2 views 384x384 + 24-token prompt, CPU, {threads} torch threads per side: "
             f"median (min) ms of the runs while other processes used < {quiet:.0%} of the machine "
             "('!': too few such runs, all runs counted); ratio = ours / theirs, of the medians (of the minima); "
             "peak RSS per process, GB",
             f"{'preset':<7} {'dtype':<5} {'blocks':>6} {'tokens':>6} {'ours':>17} {'eager':>17} {'sdpa':>17} "
             f"{'/eager':>12} {'/sdpa':>12} {'RSS ours':>8} {'eager':>6} {'sdpa':>6}  quiet runs o/e/s"]
    for r in results:
        cell = {s: f"{r[s]['median_ms']:.1f} ({r[s]['min_ms']:.1f})" for s in ("ours", "eager", "sdpa")}
        ratio = {s: f"{r['ratio_' + s]:.2f} ({r['ratio_' + s + '_min']:.2f})" for s in ("eager", "sdpa")}
        gb = [r[s]["child_peak_rss_bytes"] / 1e9 for s in ("ours", "eager", "sdpa")]
        lines.append(f"{r['preset']:<7} {r['dtype']:<5} {r['layers']:>6} {r['tokens']:>6} {cell['ours']:>17} "
                     f"{cell['eager']:>17} {cell['sdpa']:>17} {ratio['eager']:>12} {ratio['sdpa']:>12} "
                     f"{gb[0]:>8.2f} {gb[1]:>6.2f} {gb[2]:>6.2f}  "
                     + "/".join(f"{r[s]['quiet_runs']}{'' if r[s]['quiet_enough'] else '!'}"
                                for s in ("ours", "eager", "sdpa")))
    return "\n".join(lines)


def cmd_compare(a):
    work = a.workdir or tempfile.mkdtemp(prefix="sensvla-bench-vlm-hf-")
    os.makedirs(work, exist_ok=True)
    dtypes = a.dtypes.split(",")
    results = []
    try:
        presets = [("tiny", "write-tiny", 0, a.repeats)]
        if not a.skip_2b:
            presets.append((f"2b-{a.layers}", "write-2b", a.layers, a.repeats_2b))
        for preset, writer, layers, repeats in presets:
            ckpt = os.path.join(work, preset)
            if not os.path.exists(os.path.join(ckpt, "config.json")):
                check_call([a.bench, writer, ckpt])
            inputs = os.path.join(work, preset + "-inputs.safetensors")
            check_call([a.bench, "inputs", ckpt, inputs])
            for dtype in dtypes:
                results.append(measure(a, preset, ckpt, inputs, dtype, layers, repeats))
                if not a.json:
                    print(table(results[-1:], a.threads, a.quiet).splitlines()[-1], file=sys.stderr, flush=True)
    finally:
        if not a.keep:
            shutil.rmtree(work, ignore_errors=True)
    if a.json:
        print(json.dumps({"threads": a.threads, "quiet": a.quiet, "results": results}, indent=1))
    else:
        print(table(results, a.threads, a.quiet))


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("dir")
    r.add_argument("inputs")
    r.add_argument("--impl", choices=("eager", "sdpa"), required=True)
    r.add_argument("--dtype", choices=sorted(DTYPES), default="f32")
    r.add_argument("--layers", type=int, default=0)
    r.add_argument("--repeats", type=int, default=3)
    r.add_argument("--threads", type=int, default=2)
    c = sub.add_parser("compare")
    c.add_argument("--bench", required=True, help="the bench_vlm executable")
    c.add_argument("--repeats", type=int, default=15, help="timed runs per process for the tiny preset")
    c.add_argument("--repeats-2b", type=int, default=3, help="timed runs per process for the 2B shape")
    c.add_argument("--layers", type=int, default=14, help="decoder blocks of the 2B shape")
    c.add_argument("--threads", type=int, default=2)
    c.add_argument("--rounds", type=int, default=2, help="least processes per side, in rotating order")
    c.add_argument("--max-rounds", type=int, default=8, help="most processes per side while quiet runs are missing")
    c.add_argument("--min-quiet", type=int, default=3, help="quiet timed runs wanted per side")
    c.add_argument("--quiet", type=float, default=0.1,
                   help="a run is quiet when other processes used less than this share of the machine")
    c.add_argument("--dtypes", default="f32,bf16")
    c.add_argument("--skip-2b", action="store_true")
    c.add_argument("--workdir", default="")
    c.add_argument("--keep", action="store_true", help="keep the checkpoints (under --workdir)")
    c.add_argument("--json", action="store_true")
    a = p.parse_args()
    try:
        cmd_run(a) if a.cmd == "run" else cmd_compare(a)
    except (OSError, RuntimeError, ValueError) as e:
        print(f"bench_vlm_hf.py {a.cmd}: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Audit which translation units need the precompiled torch header.

Every TORCH target reuses the torch PCH (src/core/pch.h). Loading that image
costs each translation unit ~10 s on the dev VM, so sources that include no
torch header are listed in `sensvla_torch_free(...)` and compile without it
(cmake/SensvlaTargets.cmake). This script preprocesses every project source
of a configured Ninja build without the PCH and reports

  add     sources that get the PCH but include no torch header (list them in
          sensvla_torch_free in their directory's CMakeLists.txt), and
  remove  sources that include torch but compile without the PCH (drop them
          from sensvla_torch_free, or, in a torch-free library, the include).

Exit status: 0 when there is nothing to report, 1 when there is, 2 on bad
input (no build directory, no Ninja, a source that does not preprocess).
"""
import argparse
import concurrent.futures
import json
import os
import shlex
import subprocess
import sys

PCH_MARK = "cmake_pch.hxx"
TORCH_DIRS = ("/torch/", "/ATen/", "/c10/")


def fail(message):
    print(f"pch_audit: {message}", file=sys.stderr)
    sys.exit(2)


def compile_commands(build):
    """The build's compile commands, one per project source (not the PCH's own)."""
    if not os.path.isfile(os.path.join(build, "build.ninja")):
        fail(f"{build}: no build.ninja (configure with -G Ninja first)")
    try:
        out = subprocess.run(["ninja", "-C", build, "-t", "compdb"], check=True,
                             capture_output=True, text=True).stdout
        entries = json.loads(out)
    except (OSError, subprocess.CalledProcessError, json.JSONDecodeError) as e:
        fail(f"{build}: ninja -t compdb failed: {e}")
    root = os.path.dirname(os.path.abspath(__file__)).rsplit(os.sep, 1)[0]
    seen = {}
    for e in entries:
        src = os.path.normpath(os.path.join(e["directory"], e["file"]))
        if not src.startswith(root + os.sep) or not src.endswith(".cpp") or src in seen:
            continue
        if "/cmake/" in src or " -c " not in e["command"]:
            continue
        seen[src] = e
    return root, seen


def preprocess_without_pch(entry):
    """(uses_pch, includes_torch) for one compile command."""
    args = shlex.split(entry["command"])
    uses_pch = any(PCH_MARK in a for a in args)
    cmd, skip = [], 0
    for i, a in enumerate(args):
        if skip:
            skip -= 1
            continue
        if a == "-include" and i + 1 < len(args) and PCH_MARK in args[i + 1]:
            skip = 1
            continue
        if a in ("-o", "-MF", "-MT", "-MQ"):
            skip = 1
            continue
        if a in ("-c", "-MD", "-MMD", "-Winvalid-pch"):
            continue
        cmd.append(a)
    cmd += ["-E", "-H", "-o", os.devnull]
    p = subprocess.run(cmd, cwd=entry["directory"], capture_output=True, text=True)
    if p.returncode != 0:
        first = (p.stderr.strip().splitlines() or ["(no message)"])[0]
        raise RuntimeError(f"{entry['file']}: does not preprocess without the PCH: {first}")
    torch = any(line.startswith(".") and any(d in line for d in TORCH_DIRS)
                for line in p.stderr.splitlines())
    return uses_pch, torch


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("build", nargs="?", default="build", help="configured Ninja build directory (default: build)")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="preprocessors run side by side")
    ap.add_argument("--json", action="store_true", help="print the report as JSON")
    opt = ap.parse_args()

    root, entries = compile_commands(opt.build)
    add, remove = [], []
    done = 0
    tty = sys.stderr.isatty()
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, opt.jobs)) as pool:
        futures = {pool.submit(preprocess_without_pch, e): src for src, e in entries.items()}
        for f in concurrent.futures.as_completed(futures):
            src = futures[f]
            try:
                uses_pch, torch = f.result()
            except RuntimeError as e:
                fail(str(e))
            rel = os.path.relpath(src, root)
            if uses_pch and not torch:
                add.append(rel)
            elif torch and not uses_pch:
                remove.append(rel)
            done += 1
            line = f"pch_audit {done}/{len(entries)} sources"
            print(("\r" + line) if tty else line, end="" if tty else "\n", file=sys.stderr, flush=True)
    if tty:
        print(file=sys.stderr)
    add.sort()
    remove.sort()
    if opt.json:
        print(json.dumps({"sources": len(entries), "add_to_torch_free": add,
                          "remove_from_torch_free": remove}, indent=2))
    else:
        for rel in add:
            print(f"add     {rel}  (gets the torch PCH, includes no torch header)")
        for rel in remove:
            print(f"remove  {rel}  (includes torch, compiles without the PCH)")
        print(f"{len(entries)} sources, {len(add)} to add, {len(remove)} to remove")
    return 1 if add or remove else 0


if __name__ == "__main__":
    sys.exit(main())

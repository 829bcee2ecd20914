"""Whole-process times of `launcher simulate`, built-in model against the
spec model on each engine, for BENCHMARKS.md ("A short run of a spec"):
the configurations interleaved, each run in a fresh output folder, the
minimum and the median of the wall clock and of the user + system CPU
time; with --instructions, the instructions of one run of each under
valgrind's callgrind (all threads), which do not depend on the load.

Usage: python3 scripts/bench_simulate.py [--runs N] [--bin PATH] [--spec FILE]
       [--no-plots] [--instructions]
Prints the load average before and after.
"""

import argparse
import os
import re
import resource
import statistics
import subprocess
import tempfile
import time


def configs(spec):
    return [
        ("tiered (the default)", {"LAUNCHER_TAPE": "tiered"}, ["--spec", spec]),
        ("LAUNCHER_TAPE=jit", {"LAUNCHER_TAPE": "jit"}, ["--spec", spec]),
        ("LAUNCHER_TAPE=interp", {"LAUNCHER_TAPE": "interp"}, ["--spec", spec]),
        ("built-in model", {}, []),
    ]


def load():
    with open("/proc/loadavg") as f:
        return " ".join(f.read().split()[:3])


def run(binary, env, extra, out, plots):
    args = [binary, "simulate", "--quiet", "--force", "--out", out] + extra
    if not plots:
        args.append("--no-plots")
    e = dict(os.environ)
    e.pop("LAUNCHER_TAPE", None)
    e.update(env)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(args, env=e, check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall * 1e3, cpu * 1e3


def instructions(binary, env, extra, out, plots):
    with tempfile.TemporaryDirectory() as d:
        args = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={d}/cg.out",
                binary, "simulate", "--quiet", "--force", "--out", out] + extra
        if not plots:
            args.append("--no-plots")
        e = dict(os.environ)
        e.pop("LAUNCHER_TAPE", None)
        e.update(env)
        r = subprocess.run(args, env=e, check=True, stdout=subprocess.DEVNULL,
                           stderr=subprocess.PIPE, text=True)
        m = re.search(r"refs:\s+([\d,]+)", r.stderr)
        return int(m.group(1).replace(",", "")) if m else None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=15)
    ap.add_argument("--bin", default="target/release/launcher")
    ap.add_argument("--spec", default="model-spec/launcher.toml")
    ap.add_argument("--no-plots", action="store_true")
    ap.add_argument("--instructions", action="store_true")
    a = ap.parse_args()
    cs = configs(a.spec)
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "run")
        print(f"load before: {load()}")
        if a.instructions:
            for name, env, extra in cs:
                n = instructions(a.bin, env, extra, out, not a.no_plots)
                print(f"| {name} | {n / 1e6:.1f} M |")
            return
        walls = {name: [] for name, _, _ in cs}
        cpus = {name: [] for name, _, _ in cs}
        for _ in range(a.runs):
            for name, env, extra in cs:
                w, c = run(a.bin, env, extra, out, not a.no_plots)
                walls[name].append(w)
                cpus[name].append(c)
        print(f"load after: {load()}")
        print("| configuration | wall min | wall median | CPU min |")
        print("|---|---:|---:|---:|")
        for name, _, _ in cs:
            w, c = walls[name], cpus[name]
            print(f"| {name} | {min(w):.1f} ms | {statistics.median(w):.1f} ms | {min(c):.1f} ms |")


if __name__ == "__main__":
    main()

"""The table of BENCHMARKS.md "Chains at the formulation floor" from the
files scripts/bench_chains.sh writes: every timing the minimum over the
rounds (each round's own minimum of 201 batches), the op-count floor
(operations other than calls / scalar throughput + calls x ns per sin/cos
call, with the best throughput and call times of the rounds).

Usage: python3 scripts/chains_table.py [DIR [PIN_DIR]]   (default target/bench-chains;
Pinocchio's files from PIN_DIR, default DIR; its columns are blank without them)
"""

import csv
import glob
import re
import sys


def rows(path):
    with open(path) as f:
        return {int(r["n"]): r for r in csv.DictReader(f)}


def best(paths, key):
    out = {}
    for p in paths:
        for n, r in rows(p).items():
            v = r.get(key) or ""
            if v:
                out[n] = min(out.get(n, float("inf")), float(v))
    return out


def main():
    d = sys.argv[1] if len(sys.argv) > 1 else "target/bench-chains"
    pin_dir = sys.argv[2] if len(sys.argv) > 2 else d
    chain = best(glob.glob(f"{d}/chain-[0-9].csv"), "eval_min_ns")
    base = best(glob.glob(f"{d}/chain-x86-64-[0-9].csv"), "eval_min_ns")
    ops = rows(sorted(glob.glob(f"{d}/chain-[0-9].csv"))[0])
    direct, ground = {}, {}
    for n in (5, 10, 20):
        direct.update(best(glob.glob(f"{d}/direct-{n}-[0-9].csv"), "eval_min_ns"))
        ground.update(best(glob.glob(f"{d}/ground-{n}-[0-9].csv"), "eval_min_ns"))
    ops_direct = rows(f"{d}/ops-direct.csv")
    ops_ground = rows(f"{d}/ops-ground.csv")
    pin, overhead = {}, []
    for p in glob.glob(f"{pin_dir}/pinocchio-[0-9].txt"):
        text = open(p).read()
        overhead.append(float(re.search(r"no joints\): (\d+) ns", text).group(1)))
        for line in text.splitlines():
            m = re.fullmatch(r"(\d+),(\d+),(-?\d+)", line)
            if m:
                n, raw = int(m.group(1)), float(m.group(2))
                pin[n] = min(pin.get(n, (float("inf"), 0))[0], raw), 0
    ov = min(overhead) if overhead else 0.0
    tp, sin, cos = 0.0, float("inf"), float("inf")
    for p in glob.glob(f"{d}/throughput-[0-9].txt"):
        m = re.search(r"([\d.]+) per ns; sin ([\d.]+) ns, cos ([\d.]+) ns", open(p).read())
        tp, sin, cos = max(tp, float(m.group(1))), min(sin, float(m.group(2))), min(cos, float(m.group(3)))
    call = (sin + cos) / 2
    print(f"throughput {tp:.2f} add/mul per ns, sin {sin:.2f} ns, cos {cos:.2f} ns; Pinocchio call overhead {ov:.0f} ns")
    print("| n | ops, chain formulation | ops, direct | ops, ground frames | floor ns | ours compiled, chain formulation | / floor | the same for x86-64 | / floor | ours compiled, direct | ground frames compiled | Pinocchio (Python, minus overhead) | Pinocchio / ours |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for n in sorted(chain):
        r = ops[n]
        o, c = float(r["ops_after_cse"]), float(r["calls_after_cse"])
        floor = (o - c) / tp + c * call
        p = pin[n][0] - ov if n in pin else None
        f = lambda v: f"{v:,.0f}" if v is not None else ""
        b = base.get(n)
        b_floor = f"{b / floor:.2f}" if b is not None else ""
        ratio = f"{p / chain[n]:.1f}" if p is not None else ""
        print(
            f"| {n} | {o:,.0f} | {float(ops_direct[n]['ops_after_cse']):,.0f} | "
            f"{float(ops_ground[n]['ops_after_cse']):,.0f} | {floor:,.0f} | {chain[n]:,.0f} | "
            f"{chain[n] / floor:.2f} | {f(b)} | {b_floor} | {f(direct.get(n))} | {f(ground.get(n))} | "
            f"{f(p)} | {ratio} |"
        )


if __name__ == "__main__":
    main()

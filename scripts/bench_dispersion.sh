#!/usr/bin/env bash
# Times `launcher dispersion --samples 10000` (the whole command: draws,
# 10,000 launches, statistics, CSV and SVG) on 2 threads and on 1, checks
# that both write the same files, and counts the instructions per launch
# with callgrind (repeatable whatever else the machine does).
#
#   scripts/bench_dispersion.sh            (MAX_LOAD, MAX_WAIT as in bench_all.sh)
set -euo pipefail
cd "$(dirname "$0")/.."

MAX_LOAD=${MAX_LOAD:-0.7}
MAX_WAIT=${MAX_WAIT:-900}
BIN=target/release/launcher
WORK=target/bench-dispersion
cargo build --release >/dev/null 2>&1 || cargo build --release
rm -rf "$WORK"
mkdir -p "$WORK"

load1() { cut -d' ' -f1 /proc/loadavg; }
wait_quiet() {
    local waited=0
    while [ "$(echo "$(load1) > $MAX_LOAD" | bc -l)" = 1 ] && [ "$waited" -lt "$MAX_WAIT" ]; do
        sleep 10
        waited=$((waited + 10))
    done
    echo "load before: $(cut -d' ' -f1-3 /proc/loadavg) (waited ${waited} s)"
}

wait_quiet
for run in 1 2 3; do
    for t in 2 1; do
        /usr/bin/time -f "threads $t, run $run: %e s wall, %U s user" \
            "$BIN" dispersion --samples 10000 --threads "$t" --out "$WORK/t$t" --force --quiet
    done
done
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
for f in samples.csv statistics.csv histograms.csv correlation.csv; do
    cmp "$WORK/t1/$f" "$WORK/t2/$f"
done
echo "1 and 2 threads: the same files"

# Instructions: two sample counts, one thread; the difference over the
# difference of launches is the cost of one launch (its draws, its run, its
# row of samples.csv), the rest the fixed cost.
for n in 200 400; do
    valgrind --tool=callgrind --callgrind-out-file="$WORK/callgrind.$n" \
        "$BIN" dispersion --samples "$n" --threads 1 --out "$WORK/cg$n" --quiet 2>&1 |
        sed -n "s/.*Collected : \([0-9]*\)/\1/p" > "$WORK/ir.$n"
done
a=$(cat "$WORK/ir.200")
b=$(cat "$WORK/ir.400")
echo "instructions: $a (200 launches), $b (400 launches)"
echo "per launch: $(( (b - a) / 200 )), fixed: $(( a - 200 * (b - a) / 200 ))"

#!/usr/bin/env bash
# Runs every benchmark of BENCHMARKS.md, each when the machine is quiet.
#
#   scripts/bench_all.sh [criterion | scaling | rebuild | all]   (default all)
#
# Before each criterion bench it waits (up to MAX_WAIT s, default 900) for
# the 1-minute load average to drop below MAX_LOAD (default 0.7: this is a
# 2-core machine shared with other builds) and prints the load before and
# after, so a noisy figure can be recognised. Logs go to target/bench-logs/.
set -euo pipefail
cd "$(dirname "$0")/.."

WHAT=${1:-all}
MAX_LOAD=${MAX_LOAD:-0.7}
MAX_WAIT=${MAX_WAIT:-900}
LOGS=target/bench-logs
mkdir -p "$LOGS"

load1() { cut -d' ' -f1 /proc/loadavg; }
wait_quiet() {
    local waited=0
    while [ "$(echo "$(load1) > $MAX_LOAD" | bc -l)" = 1 ] && [ "$waited" -lt "$MAX_WAIT" ]; do
        sleep 10
        waited=$((waited + 10))
    done
    echo "load before: $(cut -d' ' -f1-3 /proc/loadavg) (waited ${waited} s)"
}

echo "machine: $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores"
echo "rustc: $(rustc --version)"
cargo bench --no-run >/dev/null 2>&1 || cargo bench --no-run

if [ "$WHAT" = all ] || [ "$WHAT" = criterion ]; then
    for b in model_eval codegen launch; do
        wait_quiet
        cargo bench --bench "$b" 2>&1 | tee "$LOGS/$b.log"
        echo "load after $b: $(cut -d' ' -f1-3 /proc/loadavg)"
    done
fi
if [ "$WHAT" = all ] || [ "$WHAT" = scaling ]; then
    wait_quiet
    cargo run --release --example scaling -- \
        --csv BENCHMARKS_scaling.csv --svg BENCHMARKS_scaling.svg 2>&1 | tee "$LOGS/scaling.log"
fi
if [ "$WHAT" = all ] || [ "$WHAT" = rebuild ]; then
    wait_quiet
    scripts/rebuild_time.sh 3 2>&1 | tee "$LOGS/rebuild_time.log"
fi

#!/usr/bin/env bash
# The n-link chain on a cart (examples/scaling.rs) against Pinocchio, for
# BENCHMARKS.md "Chains at the formulation floor": three rounds, each
# running, one after the other, the relative-angle chain with the chain
# formulation (n = 1 .. 20, compiled for this machine's CPU and for the
# x86-64 baseline), the same chain derived directly
# (n = 5, 10, 20), the chain in ground frames (n = 5, 10, 20), Pinocchio's
# crba + nonLinearEffects through its Python bindings (n = 1 .. 20,
# scripts/pinocchio_chain.py) and this machine's scalar throughput; the
# table takes the minimum of the three rounds of each figure.
#
#   PYTHON=venv/bin/python scripts/bench_chains.sh [OUT]   (a Python with `pip install pin`)
set -euo pipefail
cd "$(dirname "$0")/.."

PYTHON=${PYTHON:-python3}
OUT=${1:-target/bench-chains}
EX=target/release/examples/scaling
cargo build --release --example scaling
mkdir -p "$OUT"
PIN=1
"$PYTHON" -c "import pinocchio" 2>/dev/null || { PIN=0; echo "no pinocchio in $PYTHON: its column is left out"; }
for round in 1 2 3; do
    echo "round $round, load $(cut -d' ' -f1-3 /proc/loadavg)"
    # The generated code for this machine's CPU (the default, as the peers
    # are compiled), then for the portable x86-64 baseline.
    "$EX" --csv "$OUT/chain-$round.csv" --svg "$OUT/chain-$round.svg" > "$OUT/chain-$round.txt"
    "$EX" --target-cpu x86-64 --csv "$OUT/chain-x86-64-$round.csv" --svg "$OUT/chain-x86-64-$round.svg" \
        > "$OUT/chain-x86-64-$round.txt"
    for n in 5 10 20; do
        "$EX" --chains direct --min-n $n --max-n $n --csv "$OUT/direct-$n-$round.csv" \
            --svg "$OUT/direct-$n-$round.svg" > "$OUT/direct-$n-$round.txt"
        "$EX" --frames ground --min-n $n --max-n $n --csv "$OUT/ground-$n-$round.csv" \
            --svg "$OUT/ground-$n-$round.svg" > "$OUT/ground-$n-$round.txt"
    done
    [ "$PIN" = 1 ] && "$PYTHON" scripts/pinocchio_chain.py 20 > "$OUT/pinocchio-$round.txt"
    "$EX" --throughput > "$OUT/throughput-$round.txt"
done
# Operation counts of every n, each derivation (no compile: deterministic).
"$EX" --no-compile --chains direct --csv "$OUT/ops-direct.csv" --svg "$OUT/ops-direct.svg" > /dev/null
"$EX" --no-compile --frames ground --csv "$OUT/ops-ground.csv" --svg "$OUT/ops-ground.svg" > /dev/null
echo "done, load $(cut -d' ' -f1-3 /proc/loadavg)"

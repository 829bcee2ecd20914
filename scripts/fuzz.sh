#!/usr/bin/env bash
# Runs the pipeline fuzz harness (codegen/tests/it/pipeline_fuzz.rs: parse,
# lower, emit, then syn on the emitted code) for as long as asked, in rounds
# of fresh random seeds, on an optimised build.
#
#   scripts/fuzz.sh [SECONDS] [CASES_PER_ROUND]     (defaults: 3600, 2000)
#
# Each round runs CASES_PER_ROUND generated models and as many mutated specs.
# On a failure it prints the seed and proptest's smallest failing input, and
# exits 1 (`PROPTEST_RNG_SEED=<seed> PIPELINE_FUZZ_CASES=<cases> cargo test
# --release -p codegen --test it pipeline_fuzz` replays it). At the end it
# prints how many cases ran, in how many seconds, without a failure.
set -euo pipefail
cd "$(dirname "$0")/.."

secs=${1:-3600}
cases=${2:-2000}
cargo test --release -p codegen --test it --no-run >/dev/null 2>&1

start=$SECONDS
end=$((start + secs))
rounds=0
while [ "$SECONDS" -lt "$end" ]; do
    seed=$(od -An -N8 -tu8 /dev/urandom | tr -d ' ')
    if ! PROPTEST_RNG_SEED=$seed PIPELINE_FUZZ_CASES=$cases \
        cargo test -q --release -p codegen --test it pipeline_fuzz -- --test-threads 2 --nocapture \
        >/tmp/pipeline_fuzz.$$ 2>&1; then
        cat /tmp/pipeline_fuzz.$$
        rm -f /tmp/pipeline_fuzz.$$
        echo "fuzz: FAILED in round $((rounds + 1)) with PROPTEST_RNG_SEED=$seed PIPELINE_FUZZ_CASES=$cases"
        exit 1
    fi
    rounds=$((rounds + 1))
    echo "fuzz: round $rounds (seed $seed): $((2 * cases)) cases, $((SECONDS - start)) s so far"
done
rm -f /tmp/pipeline_fuzz.$$
echo "fuzz: $((rounds * 2 * cases)) cases in $((SECONDS - start)) s without a failure"

#!/usr/bin/env bash
# The rebuild a designer waits for: edit model-spec/launcher.toml, then
# `cargo build --profile $PROFILE` (default release) until target/$PROFILE/launcher is ready.
#
#   scripts/rebuild_time.sh [REPS]      (default 3)
#
# Each repetition:
#   1. `cargo build --profile $PROFILE` (untimed: brings the tree up to date);
#   2. edits model-spec/launcher.toml and times `cargo build --profile $PROFILE`
#      ("edit");
#   3. restores the spec byte for byte and times the build again ("restore":
#      the same work, a second sample).
# The edit (EDIT=...):
#   comment  (default) appends a harmless comment line: the generated model
#            code stays the same, only the embedded spec text changes;
#   formula  changes the constant of one formula (the air drag, `.../2` to
#            `.../2.5`): the equations of the ramp phase change, as when a
#            designer edits the model.
# The spec is restored on any exit (trap), also on failure or Ctrl-C. If
# someone else changed the file during a probe, only the probe's own change
# is undone (the probe line removed, the formula changed back) and a warning
# is printed. Figures are reported, never asserted. A build that had to wait
# for cargo's file lock (another build in the same target directory) is
# marked: its time includes the wait.
#
# Environment: PROFILE (default release; `designer` for the incremental
# profile of Cargo.toml), EDIT, CARGO (default cargo), CARGO_TARGET_DIR (default
# target), BREAKDOWN=0 to skip the per-unit breakdown (one more edit built
# with `cargo build --timings`), and any CARGO_PROFILE_RELEASE_* override to
# try a profile setting without editing Cargo.toml (e.g.
# CARGO_PROFILE_RELEASE_INCREMENTAL=true, best with its own CARGO_TARGET_DIR
# so that other builds are not disturbed).
set -euo pipefail
cd "$(dirname "$0")/.."

SPEC=model-spec/launcher.toml
REPS=${1:-3}
EDIT=${EDIT:-comment}
TARGET=${CARGO_TARGET_DIR:-target}
PROFILE=${PROFILE:-release}
BIN=$TARGET/$PROFILE/launcher
CARGO=${CARGO:-cargo}

FORMULA_OLD='"rho_air*CdA*dot(xi)^2/2"'
FORMULA_NEW='"rho_air*CdA*dot(xi)^2/2.5"'
case "$EDIT" in
    comment) ;;
    formula)
        if ! grep -qF "$FORMULA_OLD" "$SPEC"; then
            echo "error: EDIT=formula: $FORMULA_OLD not found in $SPEC" >&2
            exit 1
        fi
        ;;
    *) echo "error: EDIT must be comment or formula, not $EDIT" >&2; exit 1 ;;
esac

backup=$(mktemp "${TMPDIR:-/tmp}/launcher.toml.XXXXXX")
edited=$(mktemp "${TMPDIR:-/tmp}/launcher.toml.edited.XXXXXX")
log=$(mktemp "${TMPDIR:-/tmp}/rebuild_time.XXXXXX.log")
cp -p "$SPEC" "$backup"
marker="# rebuild_time.sh probe (pid $$): a harmless comment, removed when the script exits"
probing=0

# Applies the edit to the spec (and remembers the edited text).
probe() {
    # The state to come back to is the one just before this probe.
    cp -p "$SPEC" "$backup"
    probing=1
    case "$EDIT" in
        comment) printf '%s\n' "$marker" >> "$SPEC" ;;
        formula)
            # In place (same inode), the one occurrence only.
            sed "s|$(printf '%s' "$FORMULA_OLD" | sed 's/[*^.]/\\&/g')|$FORMULA_NEW|" "$SPEC" > "$edited"
            cat "$edited" > "$SPEC"
            ;;
    esac
    cp "$SPEC" "$edited"
}

# Undoes the edit: back to the original bytes if the file is as the probe
# left it, else only the probe's own change.
restore() {
    if [ "$probing" = 1 ]; then
        if cmp -s "$SPEC" "$edited"; then
            cat "$backup" > "$SPEC"
        else
            echo "warning: $SPEC was changed by someone else during the probe; undoing only the probe's change" >&2
            case "$EDIT" in
                comment) grep -vxF "$marker" "$SPEC" > "$SPEC.rebuild_time.tmp" || true ;;
                formula) sed "s|$(printf '%s' "$FORMULA_NEW" | sed 's/[*^.]/\\&/g')|$FORMULA_OLD|" "$SPEC" > "$SPEC.rebuild_time.tmp" ;;
            esac
            cat "$SPEC.rebuild_time.tmp" > "$SPEC"
            rm -f "$SPEC.rebuild_time.tmp"
        fi
        probing=0
    fi
    if ! cmp -s "$SPEC" "$backup"; then
        echo "warning: $SPEC differs from its state at the start (edited by someone else?)" >&2
    fi
}
cleanup() {
    restore
    rm -f "$backup" "$edited" "$log"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

now() { date +%s.%N; }

# Runs `cargo build --profile $PROFILE [ARGS]`, prints "seconds[ (notes)]".
timed_build() {
    local t0 t1 flag=""
    t0=$(now)
    if ! "$CARGO" build --profile "$PROFILE" "$@" >"$log" 2>&1; then
        cat "$log" >&2
        echo "error: cargo build --profile $PROFILE failed" >&2
        exit 1
    fi
    t1=$(now)
    if grep -q "Blocking waiting for file lock" "$log"; then
        flag=" (waited for the file lock)"
    fi
    if [ ! -x "$BIN" ] || [ "$BIN" -ot "$SPEC" ]; then
        flag="$flag (binary older than the spec!)"
    fi
    printf '%.2f%s' "$(echo "$t1 - $t0" | bc -l)" "$flag"
}

echo "machine: $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores; load: $(cut -d' ' -f1-3 /proc/loadavg)"
echo "rustc: $(rustc --version); edit: $EDIT"
env | grep -E '^(CARGO_PROFILE_|CARGO_TARGET_DIR|RUSTFLAGS)' | sed 's/^/env: /' || true
echo "bringing the tree up to date (untimed) ..."
timed_build >/dev/null
echo "no-op build: $(timed_build) s"

edits=()
restores=()
for i in $(seq 1 "$REPS"); do
    timed_build >/dev/null
    probe
    e=$(timed_build)
    restore
    r=$(timed_build)
    edits+=("${e%% *}")
    restores+=("${r%% *}")
    echo "rep $i: edit -> binary ready: $e s; restore -> binary ready: $r s (load $(cut -d' ' -f1 /proc/loadavg))"
done

median() { printf '%s\n' "$@" | sort -g | awk '{a[NR]=$1} END {if (NR%2) print a[(NR+1)/2]; else printf "%.2f\n", (a[NR/2]+a[NR/2+1])/2}'; }
echo "median of $REPS: edit $(median "${edits[@]}") s, restore $(median "${restores[@]}") s"

# Where the time goes: one more edit built with `--timings` (an HTML report
# under $TARGET/cargo-timings/); units that took more than 0.05 s.
if [ "${BREAKDOWN:-1}" = 1 ]; then
    timed_build >/dev/null
    probe
    e=$(timed_build --timings)
    restore
    report=$(ls -t "$TARGET"/cargo-timings/cargo-timing-*.html 2>/dev/null | head -n 1 || true)
    echo "breakdown (edit -> binary ready $e s; ${report:-no report}):"
    if [ -n "$report" ] && command -v python3 >/dev/null; then
        python3 - "$report" <<'PY'
import json, re, sys
html = open(sys.argv[1]).read()
m = re.search(r"const UNIT_DATA = (\[.*?\]);", html, re.S)
units = json.loads(m.group(1)) if m else []
for u in sorted(units, key=lambda u: u["start"]):
    if u["duration"] > 0.05:
        what = u["name"] + " " + u.get("target", "").strip()
        print(f"  {what:<40} start {u['start']:7.2f} s  took {u['duration']:6.2f} s")
PY
    fi
    timed_build >/dev/null
fi
if cmp -s "$SPEC" "$backup"; then
    echo "$SPEC restored byte for byte"
fi

#!/usr/bin/env python3
"""The flexible ramp of model-spec/launcher_flex.toml against the paper's `u`.

    scripts/flex_convergence.py [--launcher PATH] [--calibrate]

Runs the program (default target/debug/launcher; build it first with
`cargo build --bin launcher`) on variants of launcher_flex.toml written to a
temporary folder, the number of modes of the ramp's vertical bending changed
(`vertical = { modes = N, ... }`), each a spec derived in-process
(`simulate --spec`), and prints as Markdown:

- with --calibrate: the bending stiffness EI at which the single-mode,
  vertical-only reduction (vertical 1, lateral 0, torsion 0) has the static
  tip sag of launcher.toml's `u` (found by the secant method on the sag at
  rest), the value launcher_flex.toml declares;
- the reduction against launcher.toml: the sag at rest, the peak of the tip
  deflection from rest and the largest difference of the two tip deflection
  curves over the launch, and the exit quantities;
- the convergence table: 1 to 4 vertical modes (the lateral and torsion
  modes as the spec has them), the peak of the tip deflection from rest and
  the rocket's pitch rate as its front shoe leaves, what the pivot about
  its rear shoe adds (the tip-off) and the pitch rate at the exit.

Only the standard library; nothing is written outside the temporary folder.
"""

import argparse
import csv
import json
import os
import re
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FLEX = os.environ.get('FLEX_SPEC', os.path.join(ROOT, 'model-spec', 'launcher_flex.toml'))


def variant(text, vertical=None, lateral=None, torsion=None):
    for key, n in (("vertical", vertical), ("lateral", lateral), ("torsion", torsion)):
        if n is not None:
            text, k = re.subn(r"(%s = \{ modes = )\d+" % key, r"\g<1>%d" % n, text)
            if k != 1:
                sys.exit("launcher_flex.toml: expected one `%s = { modes = N, ... }`" % key)
    return text


def run(launcher, tmp, name, args):
    out = os.path.join(tmp, name)
    cmd = [launcher, "simulate", "--out", out, "--no-plots", "--quiet"] + args
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit("%s failed:\n%s" % (" ".join(cmd), r.stderr))
    with open(os.path.join(out, "summary.json")) as f:
        summary = json.load(f)
    with open(os.path.join(out, "timeseries.csv")) as f:
        rows = list(csv.DictReader(f))
    return summary, rows


def spec_run(launcher, tmp, name, text, args=()):
    path = os.path.join(tmp, name + ".toml")
    with open(path, "w") as f:
        f.write(text)
    return run(launcher, tmp, name, ["--spec", path] + list(args))


def rest_tip(summary):
    return summary["rest"]["outputs"]["tip_deflection"]


def peak(summary, name):
    for o in summary["peaks"]["outputs_from_rest"]:
        if o["name"] == name:
            return o["peak_abs"], o["t_peak"]
    sys.exit("no peak of %s in the summary" % name)


def exit_value(summary, name):
    for d in summary["exit"]["disturbances"]:
        if d["name"] == name:
            return d["value"]
    sys.exit("no exit quantity %s in the summary" % name)


def curve(rows):
    return [(float(r["t [s]"]), float(r["tip_deflection [m]"])) for r in rows]


def max_difference(a, b):
    """Largest |a(t) - b(t)| at the times of a, b interpolated linearly."""
    worst = (0.0, 0.0)
    j = 0
    for t, x in a:
        while j + 1 < len(b) and b[j + 1][0] < t:
            j += 1
        if j + 1 >= len(b):
            break
        (t0, y0), (t1, y1) = b[j], b[j + 1]
        y = y0 if t1 == t0 else y0 + (y1 - y0) * (t - t0) / (t1 - t0)
        if abs(x - y) > worst[0]:
            worst = (abs(x - y), t)
    return worst


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--launcher", default=os.path.join(ROOT, "target", "debug", "launcher"))
    ap.add_argument("--calibrate", action="store_true")
    a = ap.parse_args()
    with open(FLEX) as f:
        flex = f.read()
    reduced = variant(flex, vertical=1, lateral=0, torsion=0)
    with tempfile.TemporaryDirectory() as tmp:
        paper, paper_rows = run(a.launcher, tmp, "paper", ["--model", "launcher"])
        sag = rest_tip(paper)
        ei = float(re.search(r"^EI = \{ value = ([0-9.eE+-]+)", flex, re.M).group(1))
        if a.calibrate:
            # The sag is nearly proportional to 1/EI: secant on 1/EI.
            def sag_at(e):
                s, _ = spec_run(a.launcher, tmp, "cal", reduced, ["--set", "EI=%r" % e, "--t-end", "0.001"])
                return rest_tip(s)

            x0, x1 = 1.0 / ei, 1.0 / (1.2 * ei)
            f0, f1 = sag_at(1 / x0) - sag, sag_at(1 / x1) - sag
            for _ in range(20):
                if f1 == f0:
                    break
                x0, x1 = x1, x1 - f1 * (x1 - x0) / (f1 - f0)
                f0, f1 = f1, sag_at(1 / x1) - sag
                if abs(f1) < 1e-9 * sag:
                    break
            ei = 1 / x1
            print("Calibration: EI = %.6g N m^2 gives the reduction the sag of `u` at rest, %.4f mm "
                  "(off by %.1e m); launcher_flex.toml declares EI = %s\n"
                  % (ei, 1e3 * sag, f1, re.search(r"^EI = \{ value = ([0-9.eE+-]+)", flex, re.M).group(1)))
        s1, rows1 = spec_run(a.launcher, tmp, "reduced", reduced, ["--set", "EI=%r" % ei])
        d, td = max_difference(curve(paper_rows), curve(rows1))
        pp, tp = peak(paper, "tip_deflection")
        p1, t1 = peak(s1, "tip_deflection")
        print("| model | tip sag at rest [mm] | tip deflection peak from rest [mm] (at [s]) | rocket pitch rate at exit [rad/s] | launcher pitch rate at exit [rad/s] |")
        print("|---|---|---|---|---|")
        for name, s, p, t in (("launcher.toml (`u`)", paper, pp, tp), ("launcher_flex, 1 vertical mode only", s1, p1, t1)):
            print("| %s | %.2f | %.2f (%.3f) | %.4f | %.4f |" % (
                name, 1e3 * rest_tip(s), 1e3 * p, t,
                exit_value(s, "rocket_pitch_rate"), exit_value(s, "pitch_rate")))
        print("\nLargest difference of the tip deflection curves: %.2f mm at t = %.3f s "
              "(%.0f %% of the `u` model's peak from rest)\n" % (1e3 * d, td, 100 * d / pp))
        print("| vertical modes | tip deflection peak from rest [mm] (at [s]) | rocket pitch rate as the front shoe leaves [rad/s] | added by the pivot (tip-off) [rad/s] | rocket pitch rate at exit [rad/s] | rocket yaw rate at exit [rad/s] |")
        print("|---|---|---|---|---|---|")
        for n in range(1, 5):
            s, _ = spec_run(a.launcher, tmp, "n%d" % n, variant(flex, vertical=n), ["--set", "EI=%r" % ei])
            p, t = peak(s, "tip_deflection")
            tip = s["exit"]["tipoff"]
            print("| %d | %.3f (%.3f) | %.4f | %.4f | %.4f | %.2e |" % (
                n, 1e3 * p, t, tip["pitch_rate_at_start"], tip["pitch_rate_added"],
                exit_value(s, "rocket_pitch_rate"), exit_value(s, "rocket_yaw_rate")))


if __name__ == "__main__":
    main()

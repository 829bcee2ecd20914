"""The FMU door against the program: the FMU of the spec of `launcher` and
of `launcher_burst` (packed by `launcher-fmu --spec`, the spec derived by
the FMU's library when FMPy instantiates it; and the built-in burst, whose
phases form groups), run by FMPy in Model Exchange
with FMPy's own integrator (CVode) and in Co-Simulation (the runtime's
Dormand-Prince 5(4) in the FMU), fires the events of summary.json at their
times, ends where `launcher simulate` ends, and has its peaks.

Tolerances: within 1e-6 s where FMPy integrates (Model Exchange); in
Co-Simulation the FMU restarts its integrator at every communication
point, which moves the event times by about 1e-9 s (1e-8 s allowed).

The program is `target/debug/launcher` (built by `cargo test --workspace`),
or the one named by the environment variable LAUNCHER_PROGRAM."""

import json
import os
import pathlib
import subprocess

import fmpy
import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
PROGRAM = os.environ.get("LAUNCHER_PROGRAM", str(ROOT / "target" / "debug" / "launcher"))
PACKER = os.environ.get("LAUNCHER_FMU_PROGRAM", str(ROOT / "target" / "debug" / "launcher-fmu"))

# Per interface: how far event and end times may be from the program's.
TOLERANCE = {"ModelExchange": 1e-6, "CoSimulation": 1e-8}


def run(*args):
    exe = args[0]
    if not os.path.exists(exe):
        pytest.fail(f"{exe} is missing: build it with `cargo build --workspace`")
    subprocess.run(list(args), check=True)


@pytest.fixture(
    scope="module",
    params=[("launcher", "--spec"), ("launcher_burst", "--spec"), ("launcher_burst", "--model")],
    ids=lambda p: f"{p[0]} {p[1]}",
)
def case(request, tmp_path_factory):
    """The model, the program's summary.json, the FMU of its spec (or of
    the built-in model, for `--model`)."""
    model, how = request.param
    out = tmp_path_factory.mktemp(model)
    run(PROGRAM, "simulate", "--model", model, "--out", str(out / "run"), "--no-plots", "--quiet")
    summary = json.loads((out / "run" / "summary.json").read_text())
    what = str(ROOT / "model-spec" / f"{model}.toml") if how == "--spec" else model
    run(PACKER, how, what, "--out", str(out / "fmu"))
    return model, summary, str(out / "fmu" / f"{model}.fmu")


@pytest.mark.parametrize("kind", ["ModelExchange", "CoSimulation"])
def test_the_fmu_of_the_spec_runs_as_the_program(case, kind):
    model, want, fmu = case
    md = fmpy.read_model_description(fmu)
    assert md.modelName == model
    coordinates = [c["name"] for c in want["peaks"]["coordinates_from_rest"]]
    events = sorted({e["name"] for e in want["events"]})
    r = fmpy.simulate_fmu(
        fmu,
        fmi_type=kind,
        relative_tolerance=1e-9,
        output_interval=1e-3,
        output=coordinates + [f"fired.{e}" for e in events],
    )
    tol = TOLERANCE[kind]
    # Every event once, in the program's order, at the program's time.
    fired = {e: r[f"fired.{e}"][-1] for e in events}
    assert sorted(fired, key=fired.get) == [e["name"] for e in want["events"]]
    for e in want["events"]:
        assert fired[e["name"]] == pytest.approx(e["t"], abs=tol), e["name"]
    assert fired[want["exit"]["event"]] == pytest.approx(want["exit"]["t"], abs=tol)
    # The end: free_time after the last phase is entered (terminateSimulation).
    assert r["time"][-1] == pytest.approx(want["run"]["t_end"], abs=tol)
    # The peaks from rest, on the same 1 ms grid.
    for p in want["peaks"]["coordinates_from_rest"]:
        d = np.abs(r[p["name"]] - p["rest"])
        assert d.max() == pytest.approx(p["peak_abs"], rel=1e-6, abs=1e-12), p["name"]
        if p["peak_abs"] > 0:
            assert r["time"][np.argmax(d)] == pytest.approx(p["t_peak"], abs=1.5e-3), p["name"]

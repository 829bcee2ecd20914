"""The Python door against the program: `launcher`, `launcher_burst` and
`launcher_flex` (whose exit carries the tip-off), built in, from their spec files and from their spec text, launched with the
defaults, give the summary `launcher simulate` writes as summary.json, to
the last bit (the wall time of the run aside): the same events and exit
times, the same peaks, every other number too.

The program is `target/debug/launcher` (built by `cargo test --workspace`),
or the one named by the environment variable LAUNCHER_PROGRAM."""

import copy
import json
import os
import pathlib
import subprocess

import pytest

import launcher

ROOT = pathlib.Path(__file__).resolve().parents[2]
PROGRAM = os.environ.get("LAUNCHER_PROGRAM", str(ROOT / "target" / "debug" / "launcher"))


def program_summary(tmp_path_factory, model):
    """summary.json of `launcher simulate --model MODEL`, as a dict."""
    if not os.path.exists(PROGRAM):
        pytest.fail(f"{PROGRAM} is missing: build it with `cargo build --bin launcher`")
    out = tmp_path_factory.mktemp(model) / "run"
    subprocess.run(
        [PROGRAM, "simulate", "--model", model, "--out", str(out), "--no-plots", "--quiet"],
        check=True,
    )
    return json.loads((out / "summary.json").read_text())


def without_wall_time(summary):
    s = copy.deepcopy(summary)
    del s["integrator"]["stats"]["wall_time_s"]
    return s


@pytest.fixture(scope="module", params=["launcher", "launcher_burst", "launcher_flex"])
def reference(request, tmp_path_factory):
    return request.param, program_summary(tmp_path_factory, request.param)


def spec(model):
    return ROOT / "model-spec" / f"{model}.toml"


DOORS = {
    "built in": lambda m: launcher.launch(m),
    "Model(name).launch()": lambda m: launcher.Model(m).launch(),
    "spec file": lambda m: launcher.launch(str(spec(m))),
    "Model.from_spec": lambda m: launcher.Model.from_spec(str(spec(m))).launch(),
    "Model.from_source": lambda m: launcher.Model.from_source(
        spec(m).read_text(), f"model-spec/{m}.toml").launch(),
}


@pytest.mark.parametrize("door", DOORS)
def test_the_summary_is_the_programs(reference, door):
    model, want = reference
    run = DOORS[door](model)
    got = run.summary
    # The headline figures first, for a readable failure.
    assert [(e["name"], e["t"]) for e in got["events"]] == [
        (e["name"], e["t"]) for e in want["events"]
    ]
    assert got["exit"] == want["exit"]
    assert ("tipoff" in got["exit"]) == (model == "launcher_flex")
    assert got["run"]["t_end"] == want["run"]["t_end"]
    assert got["peaks"] == want["peaks"]
    # Then the whole document.
    assert without_wall_time(got) == without_wall_time(want)
    # The rows the module hands out are the rows the summary counts.
    assert len(run) == want["run"]["rows"]
    assert run.time[-1] == want["run"]["t_end"]


def test_the_burst_fires_its_eight_events(tmp_path_factory):
    """The figures of the reference itself: the program before the refactor
    ended the burst at t = 2.6152562869255567 s after eight events."""
    want = program_summary(tmp_path_factory, "launcher_burst")
    names = [e["name"] for e in want["events"]]
    assert names == [f"{k}_{i}" for i in range(1, 5) for k in ("release", "exit")]
    assert want["exit"]["event"] == "exit_4"
    assert want["run"]["t_end"] == want["exit"]["t"] + 1.0

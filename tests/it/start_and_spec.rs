//! Where a run starts (`--initial`, `--initial-rate`, a spec's `start`
//! and `start_rate`), `simulate --spec FILE` against the built-in model,
//! and the checks of parameter values against the spec's bounds.

use std::path::Path;
use std::process::{Command, Output};

use serde_json::Value;

fn launcher(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_launcher"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the binary runs")
}

fn spec_path(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("model-spec")
        .join(format!("{name}.toml"))
        .display()
        .to_string()
}

fn ok(o: &Output) -> String {
    assert!(
        o.status.success(),
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn failed(o: &Output) -> String {
    assert!(!o.status.success(), "expected a failure");
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// `summary.json` without the wall times (the only thing that may differ
/// between two runs of the same launch).
fn without_wall_times(mut v: Value) -> Value {
    if let Some(run) = v.get_mut("run").and_then(Value::as_object_mut) {
        run.retain(|k, _| !k.contains("wall"));
    }
    fn strip(v: &mut Value) {
        match v {
            Value::Object(m) => {
                m.retain(|k, _| !k.contains("wall"));
                m.values_mut().for_each(strip);
            }
            Value::Array(a) => a.iter_mut().for_each(strip),
            _ => {}
        }
    }
    strip(&mut v);
    v
}

/// The launcher from its spec file, derived in-process, gives the built-in
/// launcher's results number for number: the same CSV, byte for byte, and
/// the same summary but for the wall times.
#[test]
fn simulate_spec_equals_the_builtin_launcher() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(&launcher(
        d,
        &["simulate", "--no-plots", "--quiet", "--out", "builtin"],
    ));
    let spec = spec_path("launcher");
    ok(&launcher(
        d,
        &[
            "simulate",
            "--spec",
            &spec,
            "--no-plots",
            "--quiet",
            "--out",
            "spec",
        ],
    ));
    let csv = |o: &str| std::fs::read(d.join(o).join("timeseries.csv")).unwrap();
    assert!(csv("builtin") == csv("spec"), "timeseries.csv differs");
    assert_eq!(
        without_wall_times(json(&d.join("builtin/summary.json"))),
        without_wall_times(json(&d.join("spec/summary.json")))
    );
}

/// `--initial` and `--initial-rate` start the pendulum where a spec with
/// the same `start` and `start_rate` starts it: the same rows. The start is
/// not the rest state: the summary has both, and the coordinate moves.
#[test]
fn initial_options_equal_the_same_start_in_a_spec() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let source = std::fs::read_to_string(spec_path("pendulum")).unwrap();
    assert!(
        source.contains("start = 0.1"),
        "the shipped pendulum starts at 0.1"
    );
    let edited = source.replace("start = 0.1", "start = 0.3, start_rate = 1.2");
    std::fs::write(d.join("displaced.toml"), edited).unwrap();
    let cli = ok(&launcher(
        d,
        &[
            "simulate",
            "--model",
            "pendulum",
            "--initial",
            "theta=0.3",
            "--initial-rate",
            "theta=1.2",
            "--no-plots",
            "--out",
            "cli",
        ],
    ));
    assert!(
        cli.contains("start: theta = 0.30000 rad (rate 1.2000 rad/s)"),
        "{cli}"
    );
    assert!(cli.contains("rest (phase `main`): theta = 0 rad"), "{cli}");
    ok(&launcher(
        d,
        &[
            "simulate",
            "--spec",
            "displaced.toml",
            "--no-plots",
            "--quiet",
            "--out",
            "spec",
        ],
    ));
    let csv = |o: &str| std::fs::read_to_string(d.join(o).join("timeseries.csv")).unwrap();
    assert_eq!(csv("cli"), csv("spec"));
    let s = json(&d.join("cli/summary.json"));
    assert_eq!(s["start"]["q"]["theta"], 0.3);
    assert_eq!(s["start"]["qd"]["theta"], 1.2);
    assert_eq!(s["rest"]["q"]["theta"], 0.0);
    // Energy is conserved (no damping): E = m l^2 1.2^2 / 2 - m g l cos 0.3
    // (m = l = 1, g = 9.81) at every row, within the integrator's tolerance.
    let rows = csv("cli");
    let mut lines = rows.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = head
        .iter()
        .position(|h| *h == "energy")
        .expect("energy column");
    let energies: Vec<f64> = lines
        .map(|l| l.split(',').nth(col).unwrap().parse().unwrap())
        .collect();
    let e0 = 0.5 * 1.2f64.powi(2) - 9.81 * 0.3f64.cos();
    assert!(
        (energies[0] - e0).abs() < 1e-12,
        "{} against {e0}",
        energies[0]
    );
    for e in &energies {
        assert!((e - e0).abs() < 1e-7 * e0.abs(), "energy {e} against {e0}");
    }
}

/// A held start: the other coordinates settle into equilibrium around it
/// (the double pendulum's second rod hangs straight down below a first rod
/// held at 0.4 rad), and nothing moves the held one before the run.
#[test]
fn a_held_start_lets_the_others_settle() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let source = std::fs::read_to_string(spec_path("double_pendulum")).unwrap();
    // No start in the spec: only what the options say.
    let plain: String = source
        .lines()
        .map(|l| {
            if l.starts_with("theta") {
                let cut = l.find(", start").map_or(l.len(), |k| k);
                let rest = &l[cut..];
                let close = rest.rfind('}').unwrap_or(rest.len());
                format!("{}{}", &l[..cut], &rest[close..])
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    assert!(!plain.contains("start"), "{plain}");
    std::fs::write(d.join("dp.toml"), plain).unwrap();
    ok(&launcher(
        d,
        &[
            "simulate",
            "--spec",
            "dp.toml",
            "--initial",
            "theta1=0.4",
            "--t-end",
            "0.1",
            "--no-plots",
            "--quiet",
            "--out",
            "o",
        ],
    ));
    let s = json(&d.join("o/summary.json"));
    assert_eq!(s["start"]["q"]["theta1"], 0.4);
    let theta2 = s["start"]["q"]["theta2"].as_f64().unwrap();
    // theta2 is measured from the vertical: hanging straight down is 0.
    assert!(theta2.abs() < 1e-9, "theta2 = {theta2}");
}

#[test]
fn bad_starts_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let e = failed(&launcher(
        d,
        &["simulate", "--model", "pendulum", "--initial", "thet=1"],
    ));
    assert!(
        e.contains("--initial thet=1: unknown coordinate `thet` of model `pendulum` (did you mean `theta`?)"),
        "{e}"
    );
    // xi is frozen while the rocket is held: it starts at rest.
    let e = failed(&launcher(
        d,
        &["simulate", "--initial-rate", "xi=1", "--out", "o"],
    ));
    assert!(
        e.contains("coordinate `xi` is frozen in phase `held`, where the run starts"),
        "{e}"
    );
    assert!(!d.join("o").exists(), "no output after a refused run");
}

/// Parameter values are checked against the bounds the spec declares, on
/// `--set` and in a parameter file; a definition cannot be set.
#[test]
fn parameter_values_are_checked_against_the_spec() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let e = failed(&launcher(
        d,
        &["simulate", "--set", "m_r=-66", "--out", "o"],
    ));
    assert!(
        e.contains("--set m_r=-66: `m_r` = -66 is refused: it must be positive"),
        "{e}"
    );
    let e = failed(&launcher(
        d,
        &["simulate", "--set", "F_p=1000", "--out", "o"],
    ));
    assert!(
        e.contains("`F_p` is a definition") && e.contains("set the parameters it is made of"),
        "{e}"
    );
    std::fs::write(d.join("p.toml"), "m_r = 60\nc_11 = -1e5\n").unwrap();
    let e = failed(&launcher(
        d,
        &["simulate", "--params", "p.toml", "--out", "o"],
    ));
    assert!(e.contains("p.toml:2:8: `c_11` = -100000 is refused"), "{e}");
    assert!(!d.join("o").exists(), "no output after a refused run");
    // The same check for a spec derived in-process.
    let spec = spec_path("launcher");
    let e = failed(&launcher(
        d,
        &["simulate", "--spec", &spec, "--set", "m_r=0", "--out", "o"],
    ));
    assert!(e.contains("`m_r` = 0 is refused"), "{e}");
}

/// A free coordinate's natural frequency is reported as a rigid-body mode.
#[test]
fn a_rigid_body_mode_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let out = ok(&launcher(
        dir.path(),
        &[
            "simulate",
            "--model",
            "cart_pole",
            "--no-plots",
            "--out",
            "o",
        ],
    ));
    assert!(
        out.contains("natural frequencies at rest [Hz]: 0 (rigid-body mode), "),
        "{out}"
    );
}

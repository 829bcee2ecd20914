//! `launcher models`, `params`, `equations` and `verify` with `--spec FILE`:
//! the spec is derived in-process and run on its tapes (no rebuild).

use std::path::Path;
use std::process::{Command, Output};

fn launcher(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_launcher"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the binary runs")
}

fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// A spec file gives what the built-in model of the same spec gives.
#[test]
fn a_spec_file_is_described_as_its_builtin_model() {
    for name in ["pendulum", "launcher"] {
        let spec = format!("model-spec/{name}.toml");
        for cmd in ["models", "params"] {
            let (from_spec, err) = text(&launcher(&[cmd, "--spec", &spec]));
            assert!(err.is_empty(), "{cmd} --spec {spec}: {err}");
            let builtin = match cmd {
                "params" => text(&launcher(&[cmd, "--model", name])).0,
                // `models` lists every built-in model: take this one's part.
                _ => {
                    let all = format!("\n{}", text(&launcher(&[cmd])).0);
                    let start = all.find(&format!("\n{name}: ")).expect("listed") + 1;
                    let part = &all[start..];
                    part[..part.find("\n\n").map_or(part.len(), |k| k + 1)].to_string()
                }
            };
            assert_eq!(from_spec, builtin, "{cmd} --spec {spec}");
        }
    }
}

#[test]
fn verify_runs_every_check_on_a_spec_file() {
    let o = launcher(&[
        "verify",
        "--spec",
        "model-spec/double_pendulum.toml",
        "--samples",
        "25",
    ]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}{err}");
    for check in launcher::verify::CHECKS {
        let listed = out.contains(&format!("PASS {check} "));
        assert_eq!(
            listed,
            check != launcher::verify::GENERATED_EQUALS_TAPE,
            "{check}:\n{out}"
        );
    }
    // A damper with the wrong sign fails, with a non-zero exit.
    let bad = Path::new("tests/specs/wrong_sign_damper.toml");
    let o = launcher(&["verify", "--spec", &bad.display().to_string()]);
    let (out, err) = text(&o);
    assert!(!o.status.success());
    assert!(out.contains("FAIL dissipation_nonnegative"), "{out}");
    assert!(err.contains("verification failed"), "{err}");
}

#[test]
fn a_bad_spec_file_is_a_located_error() {
    for cmd in ["models", "params", "verify", "equations"] {
        let o = launcher(&[cmd, "--spec", "model-spec/no_such.toml"]);
        let (out, err) = text(&o);
        assert_eq!(o.status.code(), Some(1), "{cmd}: {out}{err}");
        assert!(out.is_empty(), "{cmd}: {out}");
        assert!(
            err.starts_with("error: model-spec/no_such.toml:"),
            "{cmd}: {err}"
        );
    }
}

/// `simulate` itself refuses what `verify` finds at random states, where
/// the run starts and with the parameter values of the run: a damper with
/// the wrong sign, a mass set negative with `--set`, a gravity direction
/// that `--set` makes longer than 1 (the spec is read: it is a unit vector
/// at its defaults and near them); exit 1, nothing
/// written.
#[test]
fn simulate_refuses_negative_dissipation_an_indefinite_mass_matrix_and_a_gravity_of_other_length() {
    let dir = std::env::temp_dir().join(format!("launcher-physics-{}", std::process::id()));
    let out = dir.join("out");
    let out = out.to_str().unwrap();
    let cases: [(&[&str], &str); 3] = [
        (
            &["--spec", "tests/specs/stepped_gravity.toml", "--set", "s=5"],
            "the gravity direction is [0, 0, 2], of length 2, with the parameter values of the \
             run (s = 5; the others at their defaults): expected a unit vector",
        ),
        (
            &["--spec", "tests/specs/wrong_sign_damper.toml"],
            "the dissipation R at the start state (x = 0) is negative for the rates [x 2.0000]",
        ),
        (
            &["--spec", "tests/specs/negative_mass.toml", "--set", "m=-1"],
            "the mass matrix at the start state (x = 0, theta = 0) is not positive definite",
        ),
    ];
    for (args, want) in cases {
        let o = launcher(&[&["simulate", "--no-plots", "--out", out], args].concat());
        let (stdout, err) = text(&o);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {stdout}{err}");
        assert!(err.contains(want), "{args:?}: {err}");
        assert!(!Path::new(out).exists(), "{args:?}: {out} written");
    }
    // The same specs with their default values run.
    for spec in [
        "tests/specs/stepped_gravity.toml",
        "tests/specs/negative_mass.toml",
    ] {
        let o = launcher(&[
            "simulate",
            "--no-plots",
            "--t-end",
            "0.1",
            "--out",
            out,
            "--spec",
            spec,
        ]);
        assert!(o.status.success(), "{spec}: {:?}", text(&o));
        std::fs::remove_dir_all(&dir).ok();
    }
}

/// `simulate --spec` on the tiered engine (the default, and
/// `LAUNCHER_TAPE=tiered`), on native code compiled before the run
/// (`jit`) and on the interpreter (`interp`) writes the same files, byte
/// for byte; a value of `LAUNCHER_TAPE` that names no engine is an error
/// that names the variable and the engines, and nothing is written.
#[test]
fn the_tape_engine_is_chosen_by_launcher_tape_and_changes_no_byte() {
    let dir = tempfile::tempdir().unwrap();
    let run = |engine: &str, out: &str| {
        Command::new(env!("CARGO_BIN_EXE_launcher"))
            .args([
                "simulate",
                "--spec",
                "model-spec/launcher.toml",
                "--no-plots",
            ])
            .args(["--quiet", "--out"])
            .arg(dir.path().join(out))
            .env("LAUNCHER_TAPE", engine)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .expect("the binary runs")
    };
    let engines = [
        ("jit", "jit"),
        ("interp", "interp"),
        ("tiered", "tiered"),
        ("", "default"),
    ];
    for (engine, out) in engines {
        let o = run(engine, out);
        let (stdout, stderr) = text(&o);
        assert!(o.status.success(), "{engine}: {stdout}{stderr}");
        assert!(!stderr.contains("note:"), "{engine}: {stderr}");
    }
    // Every line but the run's wall-clock time.
    for file in ["summary.json", "timeseries.csv"] {
        let read = |out: &str| {
            let text = std::fs::read_to_string(dir.path().join(out).join(file)).unwrap();
            (text.lines())
                .filter(|l| !l.contains("\"wall_time_s\""))
                .collect::<Vec<_>>()
                .join("\n")
        };
        assert!(
            read("jit") == read("interp"),
            "{file}: jit and interp differ"
        );
        assert!(
            read("jit") == read("tiered"),
            "{file}: jit and tiered differ"
        );
        assert!(
            read("jit") == read("default"),
            "{file}: jit and default differ"
        );
    }
    let o = run("fast", "bad");
    let (_, stderr) = text(&o);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(
        ["LAUNCHER_TAPE", "`tiered`", "`jit`", "`interp`"]
            .iter()
            .all(|w| stderr.contains(w)),
        "{stderr}"
    );
    assert!(!dir.path().join("bad").exists());
}

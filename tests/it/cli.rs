//! End-to-end tests of the `launcher` program: the built binary runs in a
//! fresh temporary folder per test.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};

use serde_json::Value;

/// A temporary folder, removed when dropped.
struct Scratch(PathBuf);

impl Scratch {
    fn new(tag: &str) -> Self {
        static COUNT: AtomicUsize = AtomicUsize::new(0);
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos());
        let dir = std::env::temp_dir().join(format!(
            "launcher-cli-{tag}-{}-{nanos}-{}",
            std::process::id(),
            COUNT.fetch_add(1, Ordering::Relaxed)
        ));
        std::fs::create_dir_all(&dir).unwrap();
        Self(dir)
    }

    fn path(&self) -> &Path {
        &self.0
    }

    /// Sorted names of the entries of `dir` (relative to the scratch folder).
    fn list(&self, dir: &str) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(self.0.join(dir))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn launcher(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_launcher"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the binary runs")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn assert_ok(o: &Output) {
    assert!(
        o.status.success(),
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status.code(),
        stdout(o),
        stderr(o)
    );
}

const COORDINATES: [&str; 5] = ["z_C", "phi", "theta", "xi", "u"];
const FIGURES: [&str; 4] = [
    "fig09_chassis_displacement.svg",
    "fig10_roll.svg",
    "fig11_pitch.svg",
    "fig12_tip_deflection.svg",
];

#[test]
fn default_run_writes_csv_json_and_plots() {
    let s = Scratch::new("default");
    let o = launcher(s.path(), &[]);
    assert_ok(&o);
    let text = stdout(&o);
    for needle in [
        "exit",
        "rocket speed",
        "z_C",
        "load_11",
        "rocket_pitch",
        "roll_rate",
    ] {
        assert!(text.contains(needle), "table lacks `{needle}`:\n{text}");
    }
    // Only the output folder: no temporary folders left behind.
    assert_eq!(s.list("."), ["out"]);
    let mut files = s.list("out");
    files.retain(|f| !f.ends_with(".svg"));
    assert_eq!(files, ["summary.json", "timeseries.csv"]);

    // summary.json
    let json: Value =
        serde_json::from_str(&std::fs::read_to_string(s.path().join("out/summary.json")).unwrap())
            .unwrap();
    let events = json["events"].as_array().unwrap();
    let exit = events
        .iter()
        .find(|e| e["name"] == "exit")
        .expect("exit event");
    let t_exit = exit["t"].as_f64().unwrap();
    assert!(t_exit > 0.0 && t_exit < 1.0, "{t_exit}");
    assert_eq!(exit["phase_after"], "free");
    assert_eq!(json["exit"]["event"], "exit");
    for group in [
        "coordinates_from_rest",
        "rates",
        "outputs",
        "outputs_from_rest",
    ] {
        let peaks = json["peaks"][group].as_array().unwrap();
        assert!(!peaks.is_empty());
        for p in peaks {
            let v = p["peak_abs"].as_f64();
            assert!(v.is_some_and(f64::is_finite), "{group}: {p}");
            assert!(p["t_peak"].as_f64().is_some_and(f64::is_finite), "{p}");
        }
    }
    let z = &json["peaks"]["coordinates_from_rest"][0];
    assert_eq!(z["name"], "z_C");
    assert!(z["peak_abs"].as_f64().unwrap() > 1e-4);
    let freqs = json["natural_frequencies_hz"].as_array().unwrap();
    assert!(!freqs.is_empty() && freqs.iter().all(|f| f.as_f64().unwrap() > 0.0));
    let stats = &json["integrator"]["stats"];
    assert!(stats["steps"].as_u64().unwrap() > 0);
    assert!(stats["rhs_evaluations"].as_u64().unwrap() > 0);
    assert!(stats["wall_time_s"].as_f64().is_some());
    assert_eq!(json["integrator"]["method"], "dopri5");
    assert!(json["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .any(|p| p["name"] == "b_cil"));
    let t_end = json["run"]["t_end"].as_f64().unwrap();
    assert!((t_end - (t_exit + 1.0)).abs() < 1e-9, "{t_end} vs {t_exit}");

    // timeseries.csv
    let mut reader = csv::Reader::from_path(s.path().join("out/timeseries.csv")).unwrap();
    let header: Vec<String> = reader.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(header[0], "t");
    assert_eq!(header[1], "phase");
    for c in COORDINATES {
        assert!(header.contains(&format!("{c}_from_rest")), "{header:?}");
        assert!(header.contains(&format!("{c}_dot")), "{header:?}");
    }
    for out in ["rocket_speed", "tip_deflection", "load_22", "thrust"] {
        assert!(header.contains(&out.to_string()), "{header:?}");
    }
    let rows: Vec<csv::StringRecord> = reader.records().map(|r| r.unwrap()).collect();
    // 1 ms grid over about 1.1 s, plus the event rows.
    assert!(rows.len() > 1000, "{} rows", rows.len());
    let times: Vec<f64> = rows.iter().map(|r| r[0].parse().unwrap()).collect();
    assert_eq!(times[0], 0.0);
    assert!(times.windows(2).all(|w| w[1] >= w[0]), "times not monotone");
    assert!((times[times.len() - 1] - t_end).abs() < 1e-12);
    assert!(rows.iter().all(|r| r.len() == header.len()));
    assert_eq!(&rows[0][1], "held");
    assert_eq!(&rows[rows.len() - 1][1], "free");
    // Displacements from rest start at zero.
    let z = header.iter().position(|h| h == "z_C_from_rest").unwrap();
    assert_eq!(rows[0][z].parse::<f64>().unwrap(), 0.0);

    // SVG plots with text.
    for f in FIGURES {
        let svg = std::fs::read_to_string(s.path().join("out").join(f)).unwrap();
        assert!(svg.contains("<svg"), "{f}");
        assert!(svg.contains("<text"), "{f} has no text");
        assert!(svg.contains("t [s]"), "{f} lacks the time axis label");
        assert!(svg.contains("from rest"), "{f} lacks the y axis label");
        assert!(svg.contains("Fig. "), "{f} lacks the title");
        assert!(svg.contains("exit ("), "{f} lacks the exit marker");
    }
}

#[test]
fn rerun_replaces_the_output_folder() {
    let s = Scratch::new("rerun");
    let o = launcher(
        s.path(),
        &["simulate", "--out", "res", "--no-plots", "--quiet"],
    );
    assert_ok(&o);
    assert!(stdout(&o).is_empty());
    std::fs::write(s.path().join("res/stale.txt"), "x").unwrap();
    let o = launcher(
        s.path(),
        &["simulate", "--out", "res", "--t-end", "0.05", "--quiet"],
    );
    assert_ok(&o);
    let files = s.list("res");
    assert!(!files.contains(&"stale.txt".to_string()), "{files:?}");
    assert!(files.contains(&"fig09_chassis_displacement.svg".to_string()));
    assert_eq!(s.list("."), ["res"]);
}

#[test]
fn rk4_to_an_absolute_end_time() {
    let s = Scratch::new("rk4");
    let o = launcher(
        s.path(),
        &[
            "simulate",
            "--integrator",
            "rk4",
            "--step",
            "1e-4",
            "--t-end",
            "0.2",
            "--no-plots",
            "--set",
            "c_11=1.2e6",
            "--output-dt",
            "0.01",
        ],
    );
    assert_ok(&o);
    let json: Value =
        serde_json::from_str(&std::fs::read_to_string(s.path().join("out/summary.json")).unwrap())
            .unwrap();
    assert_eq!(json["integrator"]["method"], "rk4");
    assert_eq!(json["integrator"]["step"], 1e-4);
    assert!((json["run"]["t_end"].as_f64().unwrap() - 0.2).abs() < 1e-12);
    let c11 = json["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "c_11")
        .unwrap();
    assert_eq!(c11["value"], 1.2e6);
}

#[test]
fn params_file_then_set() {
    let s = Scratch::new("paramsfile");
    std::fs::write(s.path().join("p.toml"), "c_11 = 2e6\nb_s = 40000\n").unwrap();
    let o = launcher(
        s.path(),
        &[
            "--params",
            "p.toml",
            "--set",
            "c_11=3e6",
            "--t-end",
            "0.02",
            "--no-plots",
            "--quiet",
        ],
    );
    assert_ok(&o);
    let json: Value =
        serde_json::from_str(&std::fs::read_to_string(s.path().join("out/summary.json")).unwrap())
            .unwrap();
    let value = |name: &str| {
        json["parameters"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["name"] == name)
            .unwrap()["value"]
            .as_f64()
            .unwrap()
    };
    assert_eq!(value("c_11"), 3e6);
    assert_eq!(value("b_s"), 4e4);
}

#[test]
fn other_models_get_one_plot_per_coordinate() {
    let s = Scratch::new("pendulum");
    let o = launcher(s.path(), &["simulate", "--model", "double_pendulum"]);
    assert_ok(&o);
    let files = s.list("out");
    assert!(
        files.contains(&"double_pendulum_theta1.svg".to_string()),
        "{files:?}"
    );
    assert!(
        files.contains(&"double_pendulum_theta2.svg".to_string()),
        "{files:?}"
    );
    assert!(stdout(&o).contains("theta1"));
}

/// Runs `args` with a pre-existing `out/marker.txt` and checks that the run
/// fails with a message containing every one of `needles` and leaves the
/// folder as it was.
fn rejects(args: &[&str], needles: &[&str]) {
    let s = Scratch::new("bad");
    std::fs::create_dir(s.path().join("out")).unwrap();
    std::fs::write(s.path().join("out/marker.txt"), "keep").unwrap();
    std::fs::write(s.path().join("bad_syntax.toml"), "c_11 = \n").unwrap();
    std::fs::write(s.path().join("bad_value.toml"), "c_11 = 2e6\nb_s = \"x\"\n").unwrap();
    std::fs::write(s.path().join("bad_name.toml"), "c_1 = 2e6\n").unwrap();
    std::fs::write(s.path().join("blocker"), "a file").unwrap();
    let before = s.list(".");
    let o = launcher(s.path(), args);
    assert!(!o.status.success(), "{args:?} succeeded:\n{}", stdout(&o));
    let err = stderr(&o);
    for n in needles {
        assert!(err.contains(n), "{args:?}: stderr lacks `{n}`:\n{err}");
    }
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(s.list("."), before, "{args:?} changed the folder");
    assert_eq!(s.list("out"), ["marker.txt"], "{args:?} wrote output");
}

#[test]
fn bad_input_is_rejected_and_writes_nothing() {
    rejects(&["--set", "c_1=5"], &["unknown parameter `c_1`", "c_11"]);
    rejects(&["--set", "c_11=abc"], &["--set", "`abc` is not a number"]);
    rejects(&["--set", "c_11=inf"], &["--set", "not a finite number"]);
    rejects(&["--set", "c_11=NaN"], &["--set", "not a finite number"]);
    rejects(&["--set", "c_11"], &["--set", "NAME=VALUE"]);
    rejects(&["--t-end", "-1"], &["--t-end", "must be > 0"]);
    rejects(&["--t-end", "0"], &["--t-end", "must be > 0"]);
    rejects(&["--free-time", "-1"], &["--free-time", "must be >= 0"]);
    rejects(
        &["--integrator", "rk4", "--step", "0"],
        &["--step", "must be > 0"],
    );
    rejects(&["--integrator", "rk4", "--step", "-1e-5"], &["--step"]);
    rejects(&["--rtol", "-1e-9"], &["--rtol", "must be > 0"]);
    rejects(&["--atol", "0"], &["--atol", "must be > 0"]);
    rejects(&["--output-dt", "0"], &["--output-dt"]);
    rejects(&["--model", "nope"], &["unknown model `nope`", "launcher"]);
    rejects(&["--params", "bad_syntax.toml"], &["bad_syntax.toml:1:"]);
    rejects(
        &["--params", "bad_value.toml"],
        &["bad_value.toml:2:7", "`b_s` must be a number"],
    );
    rejects(
        &["--params", "bad_name.toml"],
        &["bad_name.toml:1:1", "unknown parameter `c_1`"],
    );
    rejects(&["--params", "missing.toml"], &["missing.toml"]);
    rejects(&["--out", "blocker"], &["blocker", "not a folder"]);
    rejects(&["--out", "blocker/sub"], &["blocker/sub"]);
    rejects(
        &["params", "--model", "lancher"],
        &["did you mean `launcher`?"],
    );
}

/// The terms of `a - b + c*d` as (sign, sorted factors), split at top-level
/// `+` and `-`.
fn terms(expr: &str) -> Vec<(bool, Vec<String>)> {
    let mut out = Vec::new();
    let (mut depth, mut start, mut negative) = (0i32, 0usize, false);
    let bytes = expr.as_bytes();
    let mut push = |slice: &str, negative: bool| {
        let slice = slice.trim();
        if !slice.is_empty() {
            let mut f: Vec<String> = slice.split('*').map(|x| x.trim().to_string()).collect();
            f.sort();
            out.push((negative, f));
        }
    };
    for (i, &b) in bytes.iter().enumerate() {
        match b {
            b'(' => depth += 1,
            b')' => depth -= 1,
            b'+' | b'-' if depth == 0 => {
                push(&expr[start..i], negative);
                negative = b == b'-';
                start = i + 1;
            }
            _ => {}
        }
    }
    push(&expr[start..], negative);
    out.sort();
    out
}

#[test]
fn pendulum_equations_in_infix() {
    let s = Scratch::new("equations");
    let o = launcher(
        s.path(),
        &["equations", "--model", "pendulum", "--format", "infix"],
    );
    assert_ok(&o);
    let text = stdout(&o);
    let mut s_line = None;
    for line in text
        .lines()
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
    {
        let (name, expr) = line.split_once(" = ").unwrap_or_else(|| panic!("`{line}`"));
        assert!(
            name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_'),
            "`{name}`"
        );
        let mut depth = 0i32;
        for c in expr.chars() {
            depth += match c {
                '(' => 1,
                ')' => -1,
                _ => 0,
            };
            assert!(depth >= 0, "unbalanced: `{line}`");
        }
        assert_eq!(depth, 0, "unbalanced: `{line}`");
        if name == "S_theta" {
            s_line = Some(expr.to_string());
        }
    }
    let s_expr = s_line.expect("an S_theta line");
    assert!(s_expr.contains("sin(theta)"), "{s_expr}");
    assert_eq!(
        terms(&s_expr),
        terms("-c*theta_dot - m*g*l*sin(theta)"),
        "{s_expr}"
    );

    let o = launcher(s.path(), &["equations", "--model", "pendulum", "--stats"]);
    assert_ok(&o);
    assert!(stdout(&o).contains("mass_matrix_rhs"));
    let o = launcher(s.path(), &["equations", "--spec", "nope.toml"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("nope.toml:1:1"), "{}", stderr(&o));
}

#[test]
fn models_and_params() {
    let s = Scratch::new("lists");
    let o = launcher(s.path(), &["models"]);
    assert_ok(&o);
    let text = stdout(&o);
    for m in [
        "cart_pole",
        "double_pendulum",
        "launcher",
        "pendulum",
        "spring_mass_damper",
    ] {
        assert!(
            text.lines().any(|l| l.starts_with(&format!("{m}: "))),
            "{m}:\n{text}"
        );
    }
    for needle in ["release", "exit", "held", "free", "rocket_speed"] {
        assert!(text.contains(needle), "{needle}");
    }
    let o = launcher(s.path(), &["params"]);
    assert_ok(&o);
    let text = stdout(&o);
    let line = text
        .lines()
        .find(|l| l.trim_start().starts_with("b_cil "))
        .expect("b_cil listed");
    assert!(line.contains("15000") && line.contains("N s/m"), "{line}");
    assert_eq!(s.list("."), Vec::<String>::new(), "listing wrote files");
}

#[test]
fn verify_passes_a_builtin_model_and_fails_a_seeded_defect() {
    let dir = Scratch::new("verify");
    let ok = launcher(
        &dir.0,
        &["verify", "--model", "pendulum", "--samples", "50"],
    );
    assert_ok(&ok);
    assert!(stdout(&ok).contains("all checks passed"), "{}", stdout(&ok));
    let spec = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/specs/wrong_sign_damper.toml");
    let bad = launcher(
        &dir.0,
        &[
            "verify",
            "--spec",
            spec.to_str().unwrap(),
            "--samples",
            "50",
        ],
    );
    assert!(!bad.status.success(), "a wrong-sign damper must fail");
    assert!(
        stdout(&bad).contains("FAIL dissipation_nonnegative"),
        "{}",
        stdout(&bad)
    );
    assert!(
        stderr(&bad).contains("verification failed"),
        "{}",
        stderr(&bad)
    );
}

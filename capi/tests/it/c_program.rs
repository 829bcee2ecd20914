//! `tests/c/launch.c`, compiled by the system's C compiler (`$CC`, or `cc`)
//! against `include/launcher.h` and linked with the shared and the static
//! library, prints its numbers; they must be those of the same computations
//! in Rust, bit for bit (the same code runs).

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use launcher_embed::{builtin, LaunchOptions};

/// Where cargo put `liblauncher_capi.{so,a}` for this test run:
/// `target/<profile>/deps`, beside this test (`cargo test` builds them
/// there; `cargo build` copies them one folder up).
fn lib_dir() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    exe.parent().unwrap().to_path_buf()
}

fn compile(out: &Path, link: &[String]) {
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let status = Command::new(&cc)
        .args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-pedantic", "-I"])
        .arg(manifest.join("include"))
        .arg(manifest.join("tests/c/launch.c"))
        .arg("-o")
        .arg(out)
        .args(link)
        .status()
        .unwrap_or_else(|e| panic!("cannot run the C compiler `{cc}`: {e}"));
    assert!(status.success(), "{cc} failed");
}

fn run(exe: &Path) -> String {
    let out = Command::new(exe).output().unwrap();
    assert!(
        out.status.success(),
        "{} failed:\n{}",
        exe.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn parse(text: &str) -> HashMap<String, Vec<String>> {
    text.lines()
        .map(|l| {
            let mut w = l.split_whitespace().map(str::to_string);
            (w.next().unwrap(), w.collect())
        })
        .collect()
}

fn floats(v: &[String]) -> Vec<f64> {
    v.iter().map(|s| s.parse().unwrap()).collect()
}

#[test]
fn a_c_program_gets_the_numbers_of_the_rust_run() {
    let dir = lib_dir();
    let so = dir.join(format!("liblauncher_capi{}", std::env::consts::DLL_SUFFIX));
    let a = dir.join("liblauncher_capi.a");
    assert!(
        so.exists() && a.exists(),
        "libraries missing in {}",
        dir.display()
    );
    let tmp = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let dynamic = tmp.join("launch_dynamic");
    compile(
        &dynamic,
        &[
            format!("-L{}", dir.display()),
            "-llauncher_capi".into(),
            format!("-Wl,-rpath,{}", dir.display()),
            "-lm".into(),
        ],
    );
    let static_ = tmp.join("launch_static");
    compile(
        &static_,
        &[
            a.display().to_string(),
            "-lpthread".into(),
            "-ldl".into(),
            "-lm".into(),
        ],
    );
    let text = run(&dynamic);
    assert_eq!(run(&static_), text, "static and shared library differ");
    let c = parse(&text);
    assert!(c.contains_key("done"), "{text}");

    // The same in Rust.
    let mut m = builtin("launcher").unwrap();
    let info = m.info();
    let sizes: Vec<usize> = c["sizes"].iter().map(|s| s.parse().unwrap()).collect();
    assert_eq!(
        sizes,
        [
            5,
            info.outputs.len(),
            info.params.len(),
            3,
            info.events.len()
        ]
    );
    assert_eq!(c["last_coordinate"], ["u"]);
    assert_eq!(c["phase_2"], ["free"]);
    m.set_param("b_cil", 2e5).unwrap();
    assert_eq!(floats(&c["b_cil"]), [2e5]);
    m.set_phase(1).unwrap();
    let q = [0.004, -0.01, 0.02, 0.7, 0.03];
    let qd = [0.1, -0.2, 0.05, 12.0, -0.3];
    let (mut am, mut s, mut x) = (vec![0.0; 25], vec![0.0; 5], vec![0.0; 5]);
    m.mass_matrix_rhs(0.05, &q, &qd, &mut am, &mut s).unwrap();
    m.accelerations(0.05, &q, &qd, &mut x).unwrap();
    let mut out = vec![0.0; m.n_outputs()];
    m.outputs(0.05, &q, &qd, &mut out).unwrap();
    assert_eq!(floats(&c["A"]), am);
    assert_eq!(floats(&c["S"]), s);
    assert_eq!(floats(&c["qdd"]), x);
    assert_eq!(floats(&c["outputs"]), out);

    let d = LaunchOptions::default();
    assert_eq!(
        floats(&c["options"]),
        [d.rtol, d.atol, d.output_dt, d.free_time, d.max_time]
    );
    let run = m.launch(&d).unwrap();
    let exit = run.transition_event().unwrap();
    let summary = floats(&c["summary"]);
    assert_eq!(summary[0], run.t_end);
    assert_eq!(summary[1], exit.t);
    assert_eq!(summary[2], exit.index as f64);
    assert_eq!(summary[3], run.rows() as f64);
    assert_eq!(summary[4], run.events.len() as f64);
    let events: Vec<&str> = text.lines().filter(|l| l.starts_with("event ")).collect();
    assert_eq!(events.len(), 2);
    for (line, e) in events.iter().zip(&run.events) {
        let w: Vec<&str> = line.split_whitespace().collect();
        assert_eq!(w[1], e.name);
        assert_eq!(w[2].parse::<f64>().unwrap(), e.t);
        assert_eq!(
            w[3..],
            [e.phase_before.to_string(), e.phase_after.to_string()]
        );
    }
    let peaks = run.peaks();
    let peak_lines: HashMap<&str, Vec<f64>> = text
        .lines()
        .filter_map(|l| l.strip_prefix("peak "))
        .map(|l| {
            let mut w = l.split_whitespace();
            let name = w.next().unwrap();
            (name, w.map(|v| v.parse().unwrap()).collect())
        })
        .collect();
    let z = peaks.coordinates_from_rest[0];
    assert_eq!(peak_lines["z_C"], [z.rest, z.peak_abs, z.t_peak]);
    let u = peaks.coordinates_from_rest[4];
    assert_eq!(peak_lines["u"], [u.rest, u.peak_abs, u.t_peak]);
    let j = info.output_index("load_21").unwrap();
    let l21 = peaks.outputs_from_rest[j];
    assert_eq!(peak_lines["load_21"], [l21.rest, l21.peak_abs, l21.t_peak]);
    // The C program's own peak over the series equals the summary's.
    assert_eq!(floats(&c["series_peak_u"]), [u.peak_abs, u.t_peak]);
    assert_eq!(floats(&c["rest"]), run.rest);
    assert_eq!(c["phase_after_run"], ["2"]);

    // The spec derived at run time: A = m, S = -k x - c x' at k = 80.
    assert_eq!(floats(&c["spec_A"]), [2.0]);
    let s = floats(&c["spec_S"])[0];
    let exact = -80.0 * 0.1 - 0.3 * 0.5;
    assert!(
        (s - exact).abs() <= 4.0 * f64::EPSILON * 8.15,
        "S = {s}, expected {exact}"
    );
    assert_eq!(
        c["spec_error"],
        ["located"],
        "the error names the label, line and column"
    );
}

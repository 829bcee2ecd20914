//! Modes of the generated models: the launcher's modes against its own
//! simulated free oscillation after the exit, the words the docs use for
//! them, a rigid-body mode of a generated model, and `launcher modes` end to
//! end.

use std::f64::consts::TAU;

use launcher::core::modes::undamped_frequency_hz;
use launcher::core::{
    equilibrium, linearize, natural_frequencies, simulate, DampedModes, EquilibriumOptions,
    Integrator, ModeKind, OutputGrid, SimOptions,
};
use launcher::models::{cart_pole, launcher as lm};

use crate::bin::{assert_ok, launcher, stderr, stdout, Scratch};

const Z_C: usize = 0;
const PHI: usize = 1;
const THETA: usize = 2;
const U: usize = 4;

/// Rest state and damped modes of the launcher in `phase`.
fn launcher_modes(phase: &str) -> (Vec<f64>, DampedModes) {
    let mut m = lm::model();
    m.set_phase(lm::INFO.phase_index(phase).unwrap());
    let rest = equilibrium(&mut m, 0.0, &lm::INITIAL_Q, &EquilibriumOptions::default()).unwrap();
    let modes = linearize(&mut m, 0.0, &rest.q).damped_modes().unwrap();
    (rest.q, modes)
}

/// Times where the samples `(t, x)` cross zero, linearly interpolated.
fn zero_crossings(t: &[f64], x: &[f64]) -> Vec<f64> {
    (1..x.len())
        .filter(|&i| x[i - 1] * x[i] < 0.0)
        .map(|i| t[i - 1] - x[i - 1] * (t[i] - t[i - 1]) / (x[i] - x[i - 1]))
        .collect()
}

/// `(t, ln|x|)` of every extremum of `|x|` between two crossings, from a
/// parabola through the largest sample and its neighbours.
fn log_peaks(t: &[f64], x: &[f64]) -> Vec<(f64, f64)> {
    (1..x.len() - 1)
        .filter(|&i| x[i].abs() > x[i - 1].abs() && x[i].abs() >= x[i + 1].abs())
        .map(|i| {
            let (a, b, c) = (x[i - 1].abs(), x[i].abs(), x[i + 1].abs());
            let h = t[i + 1] - t[i];
            let d = 0.5 * (a - c) / (a - 2.0 * b + c);
            (t[i] + d * h, (b - 0.25 * (a - c) * d).ln())
        })
        .collect()
}

/// Least-squares slope of `(x, y)`.
fn slope(points: &[(f64, f64)]) -> f64 {
    let n = points.len() as f64;
    let mx = points.iter().map(|p| p.0).sum::<f64>() / n;
    let my = points.iter().map(|p| p.1).sum::<f64>() / n;
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    sxy / sxx
}

#[test]
fn free_oscillation_after_the_exit_shows_the_free_phase_mode() {
    // The default launch, 5 s after the start: the rocket leaves at about
    // 0.115 s and the launcher oscillates about the rest state of phase
    // `free` (without the rocket). After 1.5 s the faster, more damped modes
    // have decayed; pitch and heave then oscillate at the damped frequency of
    // one mode, and their peaks decay at its rate.
    let mut m = lm::model();
    let rest = equilibrium(&mut m, 0.0, &lm::INITIAL_Q, &EquilibriumOptions::default()).unwrap();
    let opts = SimOptions::new(
        Integrator::Dopri5 {
            rtol: 1e-10,
            atol: 1e-13,
            h_init: None,
            h_max: f64::INFINITY,
        },
        5.0,
    )
    .with_output(OutputGrid::Uniform { dt: 1e-3 });
    let rec = simulate(&mut m, 0.0, &rest.q, &[0.0; 5], &opts).unwrap();
    let free_phase = lm::INFO.phase_index("free").unwrap();
    assert_eq!(rec.events.last().unwrap().phase_after, free_phase);
    let (free_rest, modes) = launcher_modes("free");

    for coord in [THETA, Z_C] {
        let (t, x): (Vec<f64>, Vec<f64>) = rec
            .times
            .iter()
            .zip(rec.q.chunks(rec.n))
            .zip(&rec.phases)
            .filter(|((&t, _), &p)| p == free_phase && t >= 1.5)
            .map(|((&t, q), _)| (t, q[coord] - free_rest[coord]))
            .unzip();
        let zc = zero_crossings(&t, &x);
        assert!(zc.len() >= 8, "{} crossings", zc.len());
        let measured = (zc.len() - 1) as f64 / (2.0 * (zc[zc.len() - 1] - zc[0]));
        // The mode whose damped frequency is nearest.
        let nearest = modes
            .modes
            .iter()
            .filter(|m| m.kind == ModeKind::Oscillatory)
            .min_by(|a, b| {
                let da = (a.damped_frequency_hz().unwrap() - measured).abs();
                let db = (b.damped_frequency_hz().unwrap() - measured).abs();
                da.total_cmp(&db)
            })
            .unwrap();
        let f_d = nearest.damped_frequency_hz().unwrap();
        assert!(
            (measured - f_d).abs() <= 2e-3 * f_d,
            "coordinate {coord}: measured {measured} Hz, mode {f_d} Hz"
        );
        // It is the pitch mode (the roll mode, 1.6 % lower, is not excited
        // at azimuth 0; heave's mode is at 1.85 Hz).
        assert_eq!(nearest.dominant, THETA, "{nearest:?}");
        // Decay of the peaks: ln|x| falls at -Re(s).
        let rate = -slope(&log_peaks(&t, &x));
        let want = nearest.decay_rate();
        assert!(
            (rate - want).abs() <= 0.01 * want,
            "coordinate {coord}: decay rate {rate} 1/s, mode {want} 1/s"
        );
    }
}

#[test]
fn the_launchers_modes_are_what_the_docs_call_them() {
    // model-spec/launcher.toml and the README name the modes from this.
    let (_, modes) = launcher_modes("held");
    let m = &modes.modes;
    assert_eq!(m.len(), 4);
    assert!(m.iter().all(|m| m.kind == ModeKind::Oscillatory));
    // By frequency: roll (pure, the launcher is symmetric), pitch, heave,
    // the ramp's bending.
    let dominant: Vec<usize> = m.iter().map(|m| m.dominant).collect();
    assert_eq!(dominant, [PHI, THETA, Z_C, U]);
    assert!(m[0].kinetic_share[PHI] > 0.999_999);
    let f: Vec<f64> = m
        .iter()
        .map(|m| m.natural_frequency_hz().unwrap())
        .collect();
    let zeta: Vec<f64> = m.iter().map(|m| m.damping_ratio().unwrap()).collect();
    for (i, (lo, hi)) in [(1.34, 1.35), (1.37, 1.38), (1.89, 1.91), (2.17, 2.18)]
        .into_iter()
        .enumerate()
    {
        assert!(f[i] > lo && f[i] < hi, "mode {i}: {} Hz", f[i]);
    }
    // The supports' damping gives 16 to 26 % of critical in the support
    // modes, the hydro-cylinder 62 % in the ramp's.
    for z in &zeta[..3] {
        assert!(*z > 0.16 && *z < 0.26, "{zeta:?}");
    }
    assert!(zeta[3] > 0.62 && zeta[3] < 0.63, "{zeta:?}");
    // The undamped problem beside it is the one `simulate` prints.
    let mut model = lm::model();
    let rest = equilibrium(
        &mut model,
        0.0,
        &lm::INITIAL_Q,
        &EquilibriumOptions::default(),
    )
    .unwrap();
    model.set_phase(0);
    let f0 = natural_frequencies(&mut model, 0.0, &rest.q).unwrap();
    assert_eq!(f0, modes.undamped.frequencies_hz);
    // For light damping the damped natural frequency is the undamped one:
    // the roll mode is decoupled, so they agree to rounding.
    assert!((f[0] - f0[0]).abs() < 1e-12 * f0[0]);
}

#[test]
fn a_cyclic_coordinate_is_a_rigid_body_mode() {
    // The cart of the cart-pole has no spring: translation is a rigid-body
    // mode of frequency exactly 0; the pole hangs (theta = pi) and swings,
    // undamped, at the frequency of the undamped problem.
    let mut m = cart_pole::model();
    let rest = equilibrium(
        &mut m,
        0.0,
        &cart_pole::INITIAL_Q,
        &EquilibriumOptions::default(),
    )
    .unwrap();
    assert!((rest.q[1] - std::f64::consts::PI).abs() < 1e-9);
    let modes = linearize(&mut m, 0.0, &rest.q).damped_modes().unwrap();
    assert_eq!(modes.undamped_rigid, 1);
    let rigid = &modes.modes[0];
    assert_eq!(rigid.kind, ModeKind::RigidBody);
    assert_eq!(rigid.natural_frequency_hz(), Some(0.0));
    assert_eq!(rigid.dominant, 0);
    assert_eq!(rigid.kinetic_share[1], 0.0, "the pole keeps its angle");
    let w2 = &modes.undamped.eigenvalues;
    assert_eq!(undamped_frequency_hz(w2[0], w2[1]), Some(0.0));
    let swing = &modes.modes[1];
    assert_eq!(swing.kind, ModeKind::Oscillatory);
    assert!((swing.natural_frequency_hz().unwrap() - w2[1].sqrt() / TAU).abs() < 1e-12);
}

#[test]
fn modes_command_writes_its_files_and_names_the_modes() {
    let dir = Scratch::new("modes");
    let out = launcher(dir.path(), &["modes", "--out", "m"]);
    assert_ok(&out);
    let text = stdout(&out);
    assert!(text.contains("phase `held`"), "{text}");
    let rows: Vec<&str> = text.lines().filter(|l| l.contains("oscillatory")).collect();
    assert_eq!(rows.len(), 4, "{text}");
    for (row, name) in rows.iter().zip(["phi", "theta", "z_C", "u"]) {
        assert!(row.trim_end().ends_with(name), "{row}");
    }
    assert_eq!(
        dir.list("m"),
        [
            ".launcher-output",
            "mode_shapes.csv",
            "mode_shapes.svg",
            "modes.csv",
            "rest.csv"
        ]
    );
    let csv = std::fs::read_to_string(dir.path().join("m/modes.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 5);
    assert!(
        lines[0].starts_with("mode,kind,natural_frequency_hz,damped_frequency_hz,damping_ratio")
    );
    assert!(lines[1].starts_with("1,oscillatory,1.345"), "{}", lines[1]);
    let shapes = std::fs::read_to_string(dir.path().join("m/mode_shapes.csv")).unwrap();
    assert_eq!(
        shapes.lines().count(),
        1 + 4 * 4,
        "4 modes x 4 free coordinates"
    );
    let rest = std::fs::read_to_string(dir.path().join("m/rest.csv")).unwrap();
    assert!(rest.contains("output,load_21,"), "{rest}");

    // The rocket 0.8 m along the ramp, and the launcher without it.
    let out = launcher(
        dir.path(),
        &["modes", "--at", "xi=0.8", "--out", "m2", "--no-plots"],
    );
    assert_ok(&out);
    assert!(stdout(&out).contains("xi = 0.80000 m"), "{}", stdout(&out));
    assert_eq!(
        dir.list("m2"),
        [
            ".launcher-output",
            "mode_shapes.csv",
            "modes.csv",
            "rest.csv"
        ]
    );
    let out = launcher(
        dir.path(),
        &["modes", "--phase", "free", "--out", "m3", "--quiet"],
    );
    assert_ok(&out);
    assert_eq!(stdout(&out), "");

    // A rigid-body mode is named as such, with frequency 0.
    let out = launcher(
        dir.path(),
        &["modes", "--model", "cart_pole", "--out", "cp"],
    );
    assert_ok(&out);
    let text = stdout(&out);
    assert!(text.contains("rigid-body mode          0"), "{text}");
    assert!(text.contains("0 (rigid-body)"), "{text}");
}

#[test]
fn modes_command_rejects_bad_input_and_writes_nothing() {
    let dir = Scratch::new("modes-errors");
    let cases: [(&[&str], &str); 5] = [
        (&["--phase", "fre"], "no phase `fre` (did you mean `free`?)"),
        (&["--at", "x=0.3"], "no coordinate `x` (did you mean `xi`?)"),
        (
            &["--phase", "ramp", "--at", "xi=0.3"],
            "`xi` is free in phase `ramp`",
        ),
        (&["--phase", "ramp"], "nothing holds `xi`"),
        (&["--set", "EJ=1"], "unknown parameter `EJ`"),
    ];
    for (args, want) in cases {
        let mut all = vec!["modes", "--out", "m"];
        all.extend_from_slice(args);
        let out = launcher(dir.path(), &all);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {}", stderr(&out));
        assert!(stderr(&out).contains(want), "{args:?}: {}", stderr(&out));
        assert!(
            dir.list(".").is_empty(),
            "{args:?} left {:?}",
            dir.list(".")
        );
    }
    let out = launcher(dir.path(), &["modes", "--at", "xi=abc"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("coordinate `xi`: `abc` is not a number"));
}

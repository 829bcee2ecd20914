//! The paper's launch, reproduced with the default parameters of
//! `model-spec/launcher.toml`: magnitudes, symmetry, rest state and energy.

use launcher::core::{
    equilibrium, simulate, EquilibriumOptions, Integrator, Model, OutputGrid, Record, SimOptions,
};
use launcher::models::launcher as lm;

const Z_C: usize = 0;
const PHI: usize = 1;
const XI: usize = 3;
const U: usize = 4;

fn dopri(rtol: f64, t_end: f64) -> SimOptions {
    SimOptions::new(
        Integrator::Dopri5 {
            rtol,
            atol: rtol * 1e-3,
            h_init: None,
            h_max: f64::INFINITY,
        },
        t_end,
    )
    .with_output(OutputGrid::Uniform { dt: 1e-3 })
}

/// The launch from rest: the rest state and the record up to 1 s after the
/// exit (the exit is at about 0.115 s).
fn launch(sets: &[(&str, f64)]) -> (Vec<f64>, Record) {
    let mut m = lm::model();
    for (k, v) in sets {
        m.set_param(k, *v).unwrap();
    }
    let rest = equilibrium(&mut m, 0.0, &lm::INITIAL_Q, &EquilibriumOptions::default()).unwrap();
    let rec = simulate(&mut m, 0.0, &rest.q, &[0.0; 5], &dopri(1e-9, 1.12)).unwrap();
    (rest.q, rec)
}

/// The rows of coordinates of a record.
fn rows(rec: &Record) -> std::slice::Chunks<'_, f64> {
    rec.q.chunks(rec.n)
}

fn peak(rec: &Record, rest: &[f64], i: usize) -> f64 {
    rows(rec)
        .map(|q| (q[i] - rest[i]).abs())
        .fold(0.0, f64::max)
}

#[test]
fn default_launch_shows_the_papers_magnitudes() {
    let (rest, rec) = launch(&[]);
    let names: Vec<&str> = rec.events.iter().map(|e| e.name.as_str()).collect();
    assert_eq!(names, ["release", "exit"]);
    let exit = &rec.events[1];
    assert!((exit.q[XI] - 1.6).abs() < 1e-9, "exit at the end of travel");
    assert!(exit.t > 0.1 && exit.t < 0.13, "exit time {}", exit.t);
    // The paper: chassis centre-of-mass displacement up to about 0.009 m and
    // a tip deflection of about 0.03 m; within +-25 %.
    let z = peak(&rec, &rest, Z_C);
    let u = peak(&rec, &rest, U);
    assert!((0.75 * 0.009..=1.25 * 0.009).contains(&z), "z_C peak {z}");
    assert!(
        (0.75 * 0.03..=1.25 * 0.03).contains(&u),
        "tip deflection peak {u}"
    );
    // The deflection grows while the rocket travels and is largest near the
    // end of its travel: at the exit it is most of the way to its peak.
    let on_ramp: Vec<f64> = rows(&rec)
        .zip(&rec.times)
        .filter(|(_, &t)| t <= exit.t)
        .map(|(q, _)| (q[U] - rest[U]).abs())
        .collect();
    let at_exit = (exit.q[U] - rest[U]).abs();
    assert!(
        on_ramp.iter().all(|&x| x <= at_exit + 1e-12),
        "largest at the exit while on the ramp"
    );
    assert!(at_exit > 0.5 * u, "at the exit {at_exit} of the peak {u}");
}

#[test]
fn no_roll_at_azimuth_zero_and_roll_at_twenty_degrees() {
    let (_, rec) = launch(&[]);
    let roll = rows(&rec).map(|q| q[PHI].abs()).fold(0.0, f64::max);
    assert!(roll <= 1e-15, "roll {roll} at azimuth 0");
    let (rest, rec) = launch(&[("psi", 20f64.to_radians())]);
    let roll = peak(&rec, &rest, PHI);
    assert!(roll > 1e-3, "roll {roll} at azimuth 20 deg");
}

#[test]
fn thrust_on_the_rocket_leaves_the_launcher_almost_still() {
    let (rest, paper) = launch(&[]);
    let (rest_e, external) = launch(&[("thrust_external", 1.0)]);
    let (zp, ze) = (peak(&paper, &rest, Z_C), peak(&external, &rest_e, Z_C));
    assert!(
        zp > 5.0 * ze,
        "chassis: {zp} (thrust on Q_xi) vs {ze} (external force)"
    );
    // The rocket gets the same push either way.
    let (vp, ve) = (paper.events[1].qd[XI], external.events[1].qd[XI]);
    assert!((vp - ve).abs() < 0.05 * vp, "exit speeds {vp} and {ve}");
}

#[test]
fn rest_state_is_an_equilibrium() {
    let mut m = lm::model();
    let rest = equilibrium(&mut m, 0.0, &lm::INITIAL_Q, &EquilibriumOptions::default()).unwrap();
    let mut g = [0.0; 5];
    m.potential_gradient(0.0, &rest.q, &mut g);
    let residual = g.iter().map(|x| x.abs()).fold(0.0, f64::max);
    assert!(residual < 1e-9, "residual {residual} N");
    // Starting there, nothing moves before the thrust builds up.
    let mut m = lm::model();
    let rec = simulate(&mut m, 0.0, &rest.q, &[0.0; 5], &dopri(1e-10, 0.0008)).unwrap();
    let drift = peak(&rec, &rest.q, Z_C).max(peak(&rec, &rest.q, U));
    assert!(drift < 1e-9, "drift {drift} m at rest");
}

#[test]
fn energy_is_conserved_without_damping_and_forces() {
    // The thrust's parameters are declared positive, so `set_param`
    // refuses zero: the unchecked way to the parameters.
    let mut m = lm::model_with(lm::Params {
        b_s: 0.0,
        b_cil: 0.0,
        k_thrust: 0.0,
        F_max: 0.0,
        mu: 0.0,
        rho_air: 0.0,
        ..lm::Params::default()
    });
    assert!(m.set_param("k_thrust", 0.0).is_err());
    // On the ramp, released: the rocket slides back under gravity while the
    // launcher oscillates.
    m.set_phase(1);
    let q0 = [0.005, 0.002, -0.003, 0.8, 0.05];
    let qd0 = [0.05, -0.02, 0.03, 1.0, 0.2];
    let energy = |m: &mut Model, q: &[f64], qd: &[f64]| {
        m.kinetic_energy(0.0, q, qd) + m.potential_energy(0.0, q)
    };
    let e0 = energy(&mut m, &q0, &qd0);
    let rec = simulate(&mut m, 0.0, &q0, &qd0, &dopri(1e-11, 0.5)).unwrap();
    assert_eq!(m.phase(), 1, "no event in this run");
    assert!(rec.events.is_empty());
    let t0 = m.kinetic_energy(0.0, &q0, &qd0);
    let worst = (0..rec.len())
        .map(|k| (energy(&mut m, rec.q_row(k), rec.qd_row(k)) - e0).abs())
        .fold(0.0, f64::max);
    // V holds large constant parts (the supports' preloads); compare with
    // the kinetic energy that is exchanged.
    assert!(
        worst < 1e-7 * t0,
        "energy drift {worst} J of {t0} J kinetic"
    );
}

#[test]
fn the_readme_embedding_example_runs() -> Result<(), Box<dyn std::error::Error>> {
    // The example of README.md's "Embedding", as written there (run from
    // the crate's root, where the tests run).
    use launcher::scenario::{self, report, Scenario};

    let mut m = launcher::spec_model::load("model-spec/launcher.toml".as_ref())?; // or models::open("launcher")
    let sc = Scenario {
        settings: vec![("psi".into(), 20f64.to_radians())],
        ..Scenario::default()
    };
    let run = scenario::run(&mut m, &sc, &mut ())?; // `()`: no rows kept; the summary is bounded
    let exit = scenario::results::exit(&run).unwrap(); // the state at the rocket's exit
    let json = report::to_json(&run); // what `launcher simulate` writes as summary.json

    // What it claims: the exit is the launcher's `exit` event, a second
    // before the end; the built-in model runs the same launch bit for bit;
    // and the document is the one with the exit time in it.
    assert_eq!(exit.event, "exit");
    assert_eq!(run.outcome.t, exit.t + 1.0);
    let mut builtin = launcher::models::open("launcher").unwrap();
    let again = scenario::run(&mut builtin, &sc, &mut ())?;
    assert_eq!(again.outcome.t.to_bits(), run.outcome.t.to_bits());
    let doc: serde_json::Value = serde_json::from_str(&json)?;
    assert_eq!(doc["exit"]["t"].as_f64(), Some(exit.t), "{json}");
    Ok(())
}

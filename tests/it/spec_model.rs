//! `launcher::spec_model`: a spec run in-process on its tapes, through
//! `launcher_core::Model`, is the compiled model of the same spec, bit for
//! bit; a whole launch on it gives the same record.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::common::*;
use launcher::core::{
    equilibrium, simulate, EquilibriumOptions, Integrator, Model, OutputGrid, SimOptions,
};
use launcher::spec_model::{self, DynModel};

fn spec_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("model-spec")
        .join(format!("{name}.toml"))
}

fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

#[track_caller]
fn assert_same(what: &str, a: &[f64], b: &[f64]) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            same(*x, *y),
            "{what}[{k}]: compiled {x:e}, spec model {y:e}"
        );
    }
}

/// Every function of the two models at one state.
fn all<const N: usize, M: Model<N>>(m: &M, t: f64, q: &[f64; N], qd: &[f64; N]) -> Vec<f64> {
    let mut v = Vec::new();
    let mut a = [[f64::NAN; N]; N];
    let mut s = [f64::NAN; N];
    m.mass_matrix(t, q, &mut a);
    v.extend(a.concat());
    m.rhs(t, q, qd, &mut s);
    v.extend(s);
    m.mass_matrix_rhs(t, q, qd, &mut a, &mut s);
    v.extend(a.concat());
    v.extend(s);
    m.potential_gradient(t, q, &mut s);
    v.extend(s);
    m.potential_hessian(t, q, &mut a);
    v.extend(a.concat());
    m.rhs_jacobian_q(t, q, qd, &mut a);
    v.extend(a.concat());
    m.rhs_jacobian_qd(t, q, qd, &mut a);
    v.extend(a.concat());
    v.extend([
        m.kinetic_energy(t, q, qd),
        m.potential_energy(t, q),
        m.dissipation(t, q, qd),
    ]);
    m.generalized_forces(t, q, qd, &mut s);
    v.extend(s);
    let mut out = vec![f64::NAN; m.info().outputs.len()];
    m.outputs(t, q, qd, &mut out);
    v.extend(out);
    let mut ev = vec![f64::NAN; m.info().events.len()];
    m.events(t, q, qd, &mut ev);
    v.extend(ev);
    v
}

fn compare<const N: usize, M: Model<N>>(dm: DynModel, mut compiled: M, seed: u64) {
    // The switches of phases in groups follow the groups' state, not
    // set_param: they are left alone.
    let switches: Vec<String> =
        (dm.compiled().lowered().model.groups.as_ref()).map_or_else(Vec::new, |g| g.switch.clone());
    let mut sm = dm.sized::<N>().expect("the spec model has N coordinates");
    assert_eq!(sm.info(), compiled.info(), "the descriptions");
    assert_eq!(sm.initial_state(), compiled.initial_state());
    let mut rng = Rng::new(seed);
    let info = compiled.info();
    for set in 0..3 {
        for p in info
            .params
            .iter()
            .filter(|p| !switches.iter().any(|s| s == p.name))
        {
            let v = match (set, p.default) {
                (0, d) => d,
                (_, 0.0) => rng.unit(),
                (_, d) => d * rng.uniform(0.8, 1.2),
            };
            compiled.set_param(p.name, v).unwrap();
            sm.set_param(p.name, v).unwrap();
            assert_eq!(sm.param(p.name), Some(v));
        }
        for phase in 0..info.phases.len() {
            compiled.set_phase(phase);
            sm.set_phase(phase);
            // For phases in groups, the phase reported is the group furthest
            // behind: the same rule in both.
            assert_eq!(sm.phase(), compiled.phase());
            for _ in 0..20 {
                let (q, qd) = random_state(&compiled, &mut rng);
                let t = rng.uniform(0.0, 0.2);
                let what = format!("{} phase {phase}", info.name);
                assert_same(&what, &all(&compiled, t, &q, &qd), &all(&sm, t, &q, &qd));
            }
        }
    }
    let err = sm.set_param("no_such_parameter", 1.0).unwrap_err();
    assert_eq!(
        err.to_string(),
        compiled
            .set_param("no_such_parameter", 1.0)
            .unwrap_err()
            .to_string()
    );
}

#[test]
fn every_shipped_spec_loaded_equals_its_compiled_model() {
    for (k, name) in launcher::models::NAMES.iter().enumerate() {
        let dm = spec_model::load(&spec_path(name)).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(dm.info().name, *name);
        launcher::with_model!(*name, |m| compare(dm, m, 0x51ec + k as u64)).unwrap();
    }
}

/// A default launch (equilibrium at rest in `held`, then events through
/// `release` and `exit` and 1 s of free motion, rows every 1 ms) on the
/// spec model gives the compiled model's record, number for number.
#[test]
fn a_launch_on_the_spec_model_is_the_compiled_launch() {
    fn launch<const N: usize, M: Model<N>>(m: &mut M) -> launcher::core::Record<N> {
        let (q0, _) = m.initial_state();
        m.set_phase(0);
        let rest = equilibrium(&*m, 0.0, &q0, &EquilibriumOptions::default()).expect("rest");
        let integrator = Integrator::Dopri5 {
            rtol: 1e-9,
            atol: 1e-12,
            h_init: None,
            h_max: f64::INFINITY,
        };
        let opts = SimOptions::new(integrator, 1.2).with_output(OutputGrid::Uniform { dt: 1e-3 });
        simulate(m, 0.0, rest.q, [0.0; N], &opts).expect("launch")
    }
    let mut compiled = launcher::models::launcher::Model::new();
    let want = launch(&mut compiled);
    let dm = spec_model::load(&spec_path("launcher")).unwrap_or_else(|e| panic!("{e}"));
    let got = launcher::with_spec_model!(dm, |m| {
        let r = launch(&mut m);
        // The same type: the record of a 5-coordinate model.
        let r: &dyn std::any::Any = &r;
        r.downcast_ref::<launcher::core::Record<5>>().cloned()
    })
    .flatten()
    .expect("a launcher with 5 coordinates");
    assert!(
        want.events.len() >= 2 && want.len() > 1000,
        "{:?}",
        want.events
    );
    // `==` on every number, and the same bits (Debug prints each f64 so
    // that it reads back to the same value).
    assert_eq!(got, want);
    assert_eq!(format!("{got:?}"), format!("{want:?}"));
}

/// A spec of `n` masses on springs in a row.
fn masses(n: usize) -> String {
    let mut s = String::from(
        "[model]\nname = \"masses\"\n\n[parameters]\nm = { value = 1.0 }\nk = { value = 4.0 }\n\n[coordinates]\n",
    );
    for i in 1..=n {
        let _ = writeln!(s, "x_{i} = {{ range = [-1.0, 1.0], start = 0.0{i} }}");
    }
    for i in 1..=n {
        let _ = write!(
            s,
            "\n[[frame]]\nname = \"f_{i}\"\norigin = [\"x_{i}\", \"0\", \"0\"]\n\n[[body]]\nname = \"b_{i}\"\nframe = \"f_{i}\"\nmass = \"m\"\n\n[[spring]]\nname = \"s_{i}\"\nstiffness = \"k\"\ndeflection = \"x_{i}\"\n"
        );
    }
    s
}

#[test]
fn the_macro_runs_every_size_up_to_the_bound() {
    for n in [1, 7, spec_model::MAX_N, spec_model::MAX_N + 1] {
        let dm =
            spec_model::from_source(&masses(n), "masses.toml").unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(dm.dim(), n);
        let ran = launcher::with_spec_model!(dm, |m| {
            // x_i'' = -k/m x_i from x_i = 0.0i: the energy of a lossless run.
            let (q, qd) = m.initial_state();
            let opts = SimOptions::new(Integrator::Rk4 { h: 1e-3 }, 0.5);
            let r = simulate(&mut m, 0.0, q, qd, &opts).expect("runs");
            let e = |k: usize| {
                m.kinetic_energy(0.0, &r.q[k], &r.qd[k]) + m.potential_energy(0.0, &r.q[k])
            };
            (e(0) - e(r.len() - 1)).abs() / e(0)
        });
        match ran {
            Some(drift) => {
                assert!(n <= spec_model::MAX_N);
                assert!(drift < 1e-9, "{n} masses: energy drift {drift:e}");
            }
            None => assert!(n > spec_model::MAX_N),
        }
    }
}

/// With a list of sizes, the macro runs those sizes only.
#[test]
fn the_macro_runs_the_sizes_it_is_given() {
    for n in 1..=4 {
        let dm =
            spec_model::from_source(&masses(n), "masses.toml").unwrap_or_else(|e| panic!("{e}"));
        let ran = launcher::with_spec_model!(dm, [2 4], |m| m.info().coordinates.len());
        assert_eq!(ran, [2, 4].contains(&n).then_some(n), "{n} masses");
    }
}

#[test]
fn loading_a_bad_spec_names_the_place() {
    let e = spec_model::from_source(
        &masses(2).replace("mass = \"m\"", "mass = \"mm\""),
        "bad.toml",
    )
    .unwrap_err()
    .to_string();
    assert!(e.starts_with("bad.toml:"), "{e}");
    assert!(e.contains("unknown symbol `mm`"), "{e}");
    let missing = Path::new(env!("CARGO_MANIFEST_DIR")).join("model-spec/no_such_spec.toml");
    let e = spec_model::load(&missing).unwrap_err().to_string();
    assert!(e.contains("no_such_spec.toml"), "{e}");
}

/// A copy made in place (`clone_from`, as the studies make each job's
/// model) evaluates every function as a fresh copy does, bit for bit, in
/// every phase, whatever the copy held before.
#[test]
fn a_copy_made_in_place_equals_a_fresh_copy() {
    let dm = spec_model::load(&spec_path("launcher")).unwrap();
    let mut template = dm.sized::<5>().unwrap();
    template.set_param("m_r", 61.5).unwrap();
    template.set_param("b_cil", 2.2e5).unwrap();
    template.set_phase(1);
    let mut copy = template.clone();
    // The copy drifts: other parameters, another phase.
    copy.set_param("m_r", 80.0).unwrap();
    copy.set_param("EI", 1.0e6).unwrap();
    copy.set_phase(2);
    copy.clone_from(&template);
    let fresh = template.clone();
    assert_eq!(copy.phase(), 1);
    assert_eq!(copy.param("m_r"), Some(61.5));
    assert_eq!(copy.param("EI"), fresh.param("EI"));
    let (q, qd) = (
        [0.004, -0.01, 0.02, 0.7, 0.03],
        [0.1, -0.2, 0.05, 12.0, -0.3],
    );
    for phase in 0..3 {
        copy.set_phase(phase);
        let mut f = fresh.clone();
        f.set_phase(phase);
        assert_same(
            "all functions",
            &all(&copy, 0.05, &q, &qd),
            &all(&f, 0.05, &q, &qd),
        );
    }
}

//! Every shipped spec, lowered at test time with `codegen::spec::load` and
//! `codegen::lower::lower`: its tapes (`codegen::emit::tapes`, what the
//! generated Rust computes, bit for bit: `tape_bit_exact.rs`) against the
//! CAS interpreter (`Cas::eval_many`) on the same expressions, in every
//! phase, at random states, times and parameter values; and the generated
//! model's description against the spec's.
//!
//! The tape computes `a / (b * c)` where the interpreter computes
//! `a * b^-1 * c^-1`, `1.0 / x.powi(2)` for `x.powi(-2)`, so the two differ
//! by rounding: the tolerance is 1e-12 of the rounding-error magnitude of
//! the tape's evaluation (`Tape::eval_with_magnitude`, large where terms
//! cancel), so that entries that cancel to nearly zero, such as the
//! launcher's `S_zC` at rest, need no absolute tolerance.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use crate::common::*;
use codegen::cas::{Id, Sym, SymKind};
use codegen::emit::Function;
use codegen::lower::Lowered;
use codegen::tape::Inputs;
use launcher::core::Model;
use launcher::models;

/// Samples per phase and parameter set.
const SAMPLES: usize = 40;
/// Parameter sets per model (the first is the defaults).
const PARAM_SETS: usize = 4;

/// The specs this test knows, by model name.
const COVERED: [&str; 9] = [
    "cart_pole",
    "double_pendulum",
    "elastic_pendulum",
    "launcher",
    // Phases in groups, one set of equations: its tapes against the CAS
    // interpreter in `launcher verify` (`verify.rs`, every built-in model),
    // against the compiled code in `tape_bit_exact.rs`.
    "launcher_burst",
    // A beam's energies: its tapes against the CAS interpreter in `launcher
    // verify` and against the compiled code in `tape_bit_exact.rs`, as above.
    "launcher_flex",
    "pendulum",
    "spring_mass_damper",
    "tilted_pendulum",
];

fn spec_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("model-spec")
}

fn spec_files() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(spec_dir())
        .expect("model-spec/ is readable")
        .map(|e| e.expect("directory entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    v.sort();
    v
}

fn lower_file(path: &Path) -> Lowered {
    let spec = codegen::spec::load(path).unwrap_or_else(|e| panic!("{e}"));
    let label = format!("model-spec/{}", path.file_name().unwrap().to_string_lossy());
    codegen::lower::lower(&spec, &label).unwrap_or_else(|e| panic!("{e}"))
}

fn lower_model(name: &str) -> Lowered {
    let path = spec_dir().join(format!("{name}.toml"));
    let lw = lower_file(&path);
    assert_eq!(lw.model.info.name, name, "{}: model name", path.display());
    lw
}

/// Every spec in `model-spec/` is one of the models compared below: a new
/// spec must be added to this test (and its generated module to a test
/// function), a removed one removed.
#[test]
fn every_shipped_spec_is_covered() {
    let mut names: Vec<String> = Vec::new();
    for path in spec_files() {
        let spec = codegen::spec::load(&path).unwrap_or_else(|e| panic!("{e}"));
        let name = spec.name.text.clone();
        assert!(
            COVERED.contains(&name.as_str()),
            "{} defines model `{name}`, which tests/it/tape_vs_interpreter.rs does not cover: \
             add a test comparing it with launcher::models::{name}",
            path.display()
        );
        names.push(name);
    }
    names.sort();
    assert_eq!(names, COVERED, "the shipped specs are not the covered ones");
}

/// Labelled roots of one phase, in the order the generated values are
/// flattened by [`generated`].
fn phase_roots(lw: &Lowered, phase: usize) -> (Vec<String>, Vec<Id>) {
    let ph = &lw.model.phases[phase];
    let eq = &ph.eq;
    let n = eq.rhs.len();
    let mut names = Vec::new();
    let mut ids = Vec::new();
    let mut push = |name: String, id: Id| {
        names.push(name);
        ids.push(id);
    };
    for i in 0..n {
        for j in 0..n {
            push(format!("mass_matrix[{i}][{j}]"), eq.mass[i][j]);
        }
    }
    for i in 0..n {
        push(format!("rhs[{i}]"), eq.rhs[i]);
    }
    for i in 0..n {
        push(format!("potential_gradient[{i}]"), eq.potential_gradient[i]);
    }
    for (what, m) in [
        ("potential_hessian", &eq.potential_hessian),
        ("rhs_jacobian_q", &eq.rhs_jacobian_q),
        ("rhs_jacobian_qd", &eq.rhs_jacobian_qd),
    ] {
        for i in 0..n {
            for j in 0..n {
                push(format!("{what}[{i}][{j}]"), m[i][j]);
            }
        }
    }
    push("kinetic_energy".into(), eq.kinetic);
    push("potential_energy".into(), eq.potential);
    push("dissipation".into(), eq.dissipation);
    for i in 0..n {
        push(format!("generalized_forces[{i}]"), eq.forces[i]);
    }
    for (k, &o) in ph.outputs.iter().enumerate() {
        push(
            format!("outputs[{k}] ({})", lw.model.info.outputs[k].name),
            o,
        );
    }
    for (k, &e) in ph.events.iter().enumerate() {
        push(format!("events[{k}] ({})", lw.model.info.events[k].name), e);
    }
    (names, ids)
}

/// The generated model's static description is the lowered spec's.
fn check_info(lw: &Lowered, m: &Model) {
    let info = m.info();
    let gm = &lw.model;
    // One description, made from the spec's AST by lowering and written
    // out by the generator: the same value, its source included.
    assert_eq!(info, &gm.info, "{}: the description", gm.info.name);
    assert_eq!(info.name, gm.info.name);
    for a in &info.params {
        assert_eq!(
            m.param(&a.name),
            Some(a.default),
            "{}: model() value of {}",
            info.name,
            a.name
        );
    }
    assert_eq!(m.params().len(), info.params.len());
    assert_eq!(m.dim(), gm.dim());
    // One set of equations per phase, with the phase's name and frozen
    // coordinates.
    assert_eq!(info.equation_sets(), gm.phases.len());
    for (a, b) in info.phases.iter().zip(&gm.phases) {
        assert_eq!(a.name, b.name);
        assert_eq!(
            a.frozen, b.frozen,
            "{}: frozen in phase {}",
            info.name, a.name
        );
    }
    assert_eq!(lw.params.len(), info.params.len());
}

/// The order in which [`phase_roots`] flattens the functions.
const ORDER: [Function; 12] = [
    Function::MassMatrix,
    Function::Rhs,
    Function::PotentialGradient,
    Function::PotentialHessian,
    Function::RhsJacobianQ,
    Function::RhsJacobianQd,
    Function::KineticEnergy,
    Function::PotentialEnergy,
    Function::Dissipation,
    Function::GeneralizedForces,
    Function::Outputs,
    Function::Events,
];

/// Compares the tapes of `lw` with the interpreter in every phase, and the
/// description of the generated model `m` with the spec.
fn compare(lw: &Lowered, m: Model, seed: u64) {
    check_info(lw, &m);
    let cas = &lw.cas;
    let name = lw.model.info.name.clone();
    let tapes = codegen::emit::tapes(cas, &lw.model);
    let param_index: HashMap<Sym, usize> =
        lw.params.iter().enumerate().map(|(i, &s)| (s, i)).collect();
    let mut rng = Rng::new(seed);
    let mut compared = 0usize;
    for set in 0..PARAM_SETS {
        // Parameters: the defaults, then each scaled by a factor in
        // [0.8, 1.2] (zero defaults drawn in [0, 1]).
        let values: Vec<f64> = lw
            .model
            .info
            .params
            .iter()
            .map(|p| {
                if set == 0 {
                    p.default
                } else if p.default == 0.0 {
                    rng.unit()
                } else {
                    p.default * rng.uniform(0.8, 1.2)
                }
            })
            .collect();
        let pre = tapes.precompute_values(&values);
        for phase in 0..lw.model.phases.len() {
            let (labels, roots) = phase_roots(lw, phase);
            for sample in 0..SAMPLES {
                let (q, qd) = random_state(&m, &mut rng);
                // Half the samples early (the launcher's thrust builds up
                // until 0.04 s), half over a longer span.
                let t = if sample % 2 == 0 {
                    rng.uniform(0.0, 0.08)
                } else {
                    rng.uniform(0.0, 10.0)
                };
                let env = |s: Sym| -> f64 {
                    match cas.sym_kind(s) {
                        SymKind::Param => values[param_index[&s]],
                        SymKind::Coord(i) => q[i],
                        SymKind::Rate(i) => qd[i],
                        SymKind::Time => t,
                        SymKind::Temp => panic!(
                            "{name}: placeholder symbol `{}` in an equation",
                            cas.sym_name(s)
                        ),
                    }
                };
                let want = cas.eval_many(&roots, &env);
                let inputs = Inputs {
                    params: &values,
                    pre: &pre,
                    t,
                    q: &q,
                    qd: &qd,
                };
                let (mut got, mut mag) = (Vec::new(), Vec::new());
                for f in ORDER {
                    let tape = tapes.get(phase, f);
                    let (mut v, mut g) = (vec![0.0; tape.outputs], vec![0.0; tape.outputs]);
                    tape.eval_with_magnitude(&inputs, &mut v, &mut g);
                    got.extend(v);
                    mag.extend(g);
                }
                assert_eq!(got.len(), want.len(), "{name}: number of values");
                for k in 0..want.len() {
                    let (g, w) = (got[k], want[k]);
                    assert!(
                        (g.is_nan() && w.is_nan())
                            || (g.is_finite() == w.is_finite()
                                && (g == w || (g - w).abs() <= 1e-12 * mag[k])),
                        "{name}, phase {phase}, {}: tape {g:e}, interpreter {w:e} \
                         (difference {:e}, magnitude {:e}) at t = {t}, q = {q:?}, qd = {qd:?}, \
                         params = {values:?}",
                        labels[k],
                        (g - w).abs(),
                        mag[k]
                    );
                    compared += 1;
                }
            }
        }
    }
    assert!(compared > 0);
}

#[test]
fn pendulum_tapes_equal_interpreter() {
    compare(&lower_model("pendulum"), models::pendulum::model(), 101);
}

#[test]
fn spring_mass_damper_tapes_equal_interpreter() {
    compare(
        &lower_model("spring_mass_damper"),
        models::spring_mass_damper::model(),
        102,
    );
}

#[test]
fn double_pendulum_tapes_equal_interpreter() {
    compare(
        &lower_model("double_pendulum"),
        models::double_pendulum::model(),
        103,
    );
}

#[test]
fn cart_pole_tapes_equal_interpreter() {
    compare(&lower_model("cart_pole"), models::cart_pole::model(), 104);
}

#[test]
fn elastic_pendulum_tapes_equal_interpreter() {
    compare(
        &lower_model("elastic_pendulum"),
        models::elastic_pendulum::model(),
        106,
    );
}

#[test]
fn tilted_pendulum_tapes_equal_interpreter() {
    compare(
        &lower_model("tilted_pendulum"),
        models::tilted_pendulum::model(),
        107,
    );
}

#[test]
fn launcher_tapes_equal_interpreter() {
    compare(&lower_model("launcher"), models::launcher::model(), 105);
}

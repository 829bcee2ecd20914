//! A function split into pieces computes what the whole function computes.
//!
//! `build.rs` emits the launcher a second time with every function over
//! more than 200 operations split into pieces (`EmitOptions::piece_ops`),
//! which share the values they need through an array. The statements are
//! the same, only distributed over several functions, so the two modules
//! must agree bit for bit, in every phase, at random states.

use crate::common::*;
use launcher::core::Model;

#[allow(
    clippy::all,
    clippy::pedantic,
    non_snake_case,
    unused_variables,
    unused_parens,
    missing_docs,
    dead_code
)]
mod split {
    include!(concat!(env!("OUT_DIR"), "/launcher_pieces.rs"));
}

const SPLIT_SRC: &str = include_str!(concat!(env!("OUT_DIR"), "/launcher_pieces.rs"));

/// Every function of the model at one state, flattened.
fn all(m: &mut Model, t: f64, q: &[f64], qd: &[f64]) -> Vec<f64> {
    let n = m.dim();
    let ev = evaluate(m, t, q, qd);
    let mut v = Vec::new();
    v.extend(ev.a);
    v.extend(ev.s);
    v.extend(ev.grad);
    v.extend(ev.hess);
    v.extend(ev.jq);
    v.extend(ev.jqd);
    v.extend([ev.t, ev.v, ev.r]);
    v.extend(ev.q_forces);
    let mut a = vec![0.0; n * n];
    let mut s = vec![0.0; n];
    m.mass_matrix_rhs(t, q, qd, &mut a, &mut s);
    v.extend(a);
    v.extend(s);
    let mut out = vec![f64::NAN; m.n_outputs()];
    m.outputs(t, q, qd, &mut out);
    v.extend(out);
    let mut evs = vec![f64::NAN; m.n_events()];
    m.events(t, q, qd, &mut evs);
    v.extend(evs);
    let mut qdd = vec![f64::NAN; n];
    let solved = m.accelerations(t, q, qd, &mut qdd);
    v.push(if solved.is_ok() { 1.0 } else { 0.0 });
    v.extend(qdd);
    v
}

#[test]
fn the_split_module_has_pieces() {
    for f in [
        "mass_matrix_rhs",
        "rhs_jacobian_q",
        "rhs_jacobian_qd",
        "outputs",
    ] {
        assert!(
            SPLIT_SRC.contains(&format!("fn {f}_part1(")),
            "{f} is not split"
        );
    }
    // The header records the pieces per function.
    assert!(SPLIT_SRC.contains("pieces"));
}

#[test]
fn pieces_compute_the_same_numbers_bit_for_bit() {
    let mut whole = launcher::models::launcher::model();
    let mut parts = split::model();
    assert_eq!(parts.info(), whole.info());
    let info = whole.shared_info().clone();
    let mut rng = Rng::new(0x9e37_79b9);
    for phase in 0..info.phases.len() {
        whole.set_phase(phase);
        parts.set_phase(phase);
        for _ in 0..50 {
            let q: [f64; 5] = std::array::from_fn(|k| rng.in_range(info.coordinates[k].range));
            let qd: [f64; 5] =
                std::array::from_fn(|k| rng.in_range(info.coordinates[k].rate_range));
            let t = rng.uniform(0.0, 0.2);
            let a = all(&mut whole, t, &q, &qd);
            let b = all(&mut parts, t, &q, &qd);
            assert_eq!(a.len(), b.len());
            for (k, (x, y)) in a.iter().zip(&b).enumerate() {
                assert!(
                    x.to_bits() == y.to_bits(),
                    "phase {phase}, value {k}: whole {x:e}, pieces {y:e} at q = {q:?}, qd = {qd:?}, t = {t}"
                );
            }
        }
    }
}

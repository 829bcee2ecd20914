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
fn all<const N: usize, M: Model<N>>(m: &M, t: f64, q: &[f64; N], qd: &[f64; N]) -> Vec<f64> {
    let ev = evaluate(m, t, q, qd);
    let mut v = Vec::new();
    v.extend(ev.a.iter().flatten());
    v.extend(ev.s);
    v.extend(ev.grad);
    v.extend(ev.hess.iter().flatten());
    v.extend(ev.jq.iter().flatten());
    v.extend(ev.jqd.iter().flatten());
    v.extend([ev.t, ev.v, ev.r]);
    v.extend(ev.q_forces);
    let mut a = [[0.0; N]; N];
    let mut s = [0.0; N];
    m.mass_matrix_rhs(t, q, qd, &mut a, &mut s);
    v.extend(a.iter().flatten());
    v.extend(s);
    let mut out = vec![f64::NAN; m.info().outputs.len()];
    m.outputs(t, q, qd, &mut out);
    v.extend(out);
    let mut evs = vec![f64::NAN; m.info().events.len()];
    m.events(t, q, qd, &mut evs);
    v.extend(evs);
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
    let mut whole = launcher::models::launcher::Model::new();
    let mut parts = split::Model::new();
    let info = whole.info();
    let mut rng = Rng::new(0x9e37_79b9);
    for phase in 0..info.phases.len() {
        whole.set_phase(phase);
        parts.set_phase(phase);
        for _ in 0..50 {
            let q: [f64; 5] = std::array::from_fn(|k| rng.in_range(info.coordinates[k].range));
            let qd: [f64; 5] =
                std::array::from_fn(|k| rng.in_range(info.coordinates[k].rate_range));
            let t = rng.uniform(0.0, 0.2);
            let a = all(&whole, t, &q, &qd);
            let b = all(&parts, t, &q, &qd);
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

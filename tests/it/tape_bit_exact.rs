//! The tapes of every shipped spec, evaluated by the interpreter, equal the
//! compiled model bit for bit: every function, in every phase, at random
//! states, times and parameter values (two NaNs count as equal).
//!
//! The tapes are made at test time from the spec text embedded in the
//! program (`launcher::models::SPECS`, the text `build.rs` generated the
//! models from), so this checks that the renderer writes what the tape
//! computes and that the compiler computes what the text says (see
//! `codegen::tape` for why it can).

use crate::common::*;
use codegen::emit::{Function, ModelTapes};
use codegen::lower::Lowered;
use codegen::tape::{Dims, Inputs, Program};
use launcher::core::Model;

/// Samples per phase and parameter set.
const SAMPLES: usize = 40;
/// Parameter sets per model (the first is the defaults).
const PARAM_SETS: usize = 3;

fn lowered(name: &str) -> Lowered {
    let (_, path, source) = launcher::models::SPECS
        .iter()
        .find(|s| s.0 == name)
        .expect("a shipped spec");
    let spec = codegen::spec::parse(source, path).unwrap_or_else(|e| panic!("{e}"));
    codegen::lower::lower(&spec, path).unwrap_or_else(|e| panic!("{e}"))
}

/// The outputs of `f` of the compiled model, flattened in tape order.
fn compiled<const N: usize, M: Model<N>>(
    m: &M,
    f: Function,
    t: f64,
    q: &[f64; N],
    qd: &[f64; N],
) -> Vec<f64> {
    let info = m.info();
    let mut a = [[f64::NAN; N]; N];
    let mut v = [f64::NAN; N];
    match f {
        Function::MassMatrix => {
            m.mass_matrix(t, q, &mut a);
            a.concat()
        }
        Function::Rhs => {
            m.rhs(t, q, qd, &mut v);
            v.to_vec()
        }
        Function::MassMatrixRhs => {
            m.mass_matrix_rhs(t, q, qd, &mut a, &mut v);
            let mut out = a.concat();
            out.extend(v);
            out
        }
        Function::PotentialGradient => {
            m.potential_gradient(t, q, &mut v);
            v.to_vec()
        }
        Function::PotentialHessian => {
            m.potential_hessian(t, q, &mut a);
            a.concat()
        }
        Function::RhsJacobianQ => {
            m.rhs_jacobian_q(t, q, qd, &mut a);
            a.concat()
        }
        Function::RhsJacobianQd => {
            m.rhs_jacobian_qd(t, q, qd, &mut a);
            a.concat()
        }
        Function::KineticEnergy => vec![m.kinetic_energy(t, q, qd)],
        Function::PotentialEnergy => vec![m.potential_energy(t, q)],
        Function::Dissipation => vec![m.dissipation(t, q, qd)],
        Function::GeneralizedForces => {
            m.generalized_forces(t, q, qd, &mut v);
            v.to_vec()
        }
        Function::Outputs => {
            let mut out = vec![f64::NAN; info.outputs.len()];
            m.outputs(t, q, qd, &mut out);
            out
        }
        Function::Events => {
            let mut out = vec![f64::NAN; info.events.len()];
            m.events(t, q, qd, &mut out);
            out
        }
    }
}

fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

/// Compares the tapes of `lw` with the compiled model `m`, through the
/// plain tape walk and through the interpreter's program.
fn compare<const N: usize, M: Model<N>>(lw: &Lowered, mut m: M, seed: u64) -> usize {
    let tapes: ModelTapes = codegen::emit::tapes(&lw.cas, &lw.model);
    let name = &lw.model.name;
    let dims = Dims {
        params: lw.model.params.len(),
        pre: tapes.n_pre(),
        coords: N,
    };
    let programs: Vec<Vec<Program>> = tapes
        .phases
        .iter()
        .map(|ph| ph.iter().map(|t| Program::new(t, dims)).collect())
        .collect();
    let pre_program = Program::new(
        &tapes.precompute,
        Dims {
            pre: 0,
            coords: 0,
            ..dims
        },
    );
    let mut rng = Rng::new(seed);
    let mut slots = Vec::new();
    let mut work = Vec::new();
    let mut compared = 0;
    for set in 0..PARAM_SETS {
        // The switches of phases in groups follow the groups' state (set
        // with the phase below, all groups in their first phase): they
        // keep their defaults, which are that state.
        let switch = |name: &str| {
            (lw.model.groups.as_ref()).is_some_and(|g| g.switch.iter().any(|s| s == name))
        };
        let params: Vec<f64> = (lw.model.params.iter())
            .map(|p| match (set, p.default) {
                _ if switch(&p.name) => p.default,
                (0, d) => d,
                (_, 0.0) => rng.unit(),
                (_, d) => d * rng.uniform(0.8, 1.2),
            })
            .collect();
        for (p, &v) in lw.model.params.iter().zip(&params) {
            m.set_param(&p.name, v).unwrap();
        }
        let mut pre = vec![f64::NAN; tapes.n_pre()];
        let none = Inputs {
            params: &params,
            pre: &[],
            t: 0.0,
            q: &[],
            qd: &[],
        };
        tapes.precompute.eval(&none, &mut slots, &mut pre);
        let mut pre2 = vec![f64::NAN; tapes.n_pre()];
        pre_program.eval(&none, &mut work, &mut pre2);
        assert!(pre.iter().zip(&pre2).all(|(a, b)| same(*a, *b)));
        for phase in 0..lw.model.phases.len() {
            m.set_phase(phase);
            for sample in 0..SAMPLES {
                let (q, qd) = random_state(&m, &mut rng);
                let t = if sample % 2 == 0 {
                    rng.uniform(0.0, 0.08)
                } else {
                    rng.uniform(0.0, 10.0)
                };
                let inputs = Inputs {
                    params: &params,
                    pre: &pre,
                    t,
                    q: &q,
                    qd: &qd,
                };
                for f in Function::ALL {
                    let want = compiled(&m, f, t, &q, &qd);
                    let tape = tapes.get(phase, f);
                    let mut got = vec![f64::NAN; tape.outputs];
                    tape.eval(&inputs, &mut slots, &mut got);
                    let mut fast = vec![f64::NAN; tape.outputs];
                    programs[phase][f.index()].eval(&inputs, &mut work, &mut fast);
                    assert_eq!(got.len(), want.len(), "{name} {f}: outputs");
                    for k in 0..want.len() {
                        assert!(
                            same(got[k], want[k]) && same(fast[k], want[k]),
                            "{name}, phase {phase}, {f}[{k}]: compiled {:e} ({:#x}), tape {:e} \
                             ({:#x}), program {:e} at t = {t}, q = {q:?}, qd = {qd:?}, \
                             params = {params:?}",
                            want[k],
                            want[k].to_bits(),
                            got[k],
                            got[k].to_bits(),
                            fast[k]
                        );
                        compared += 1;
                    }
                }
            }
        }
    }
    compared
}

#[test]
fn every_shipped_model_runs_bit_for_bit_on_its_tapes() {
    for (k, name) in launcher::models::NAMES.iter().enumerate() {
        let lw = lowered(name);
        let compared = launcher::with_model!(*name, |m| compare(&lw, m, 0x7a9e + k as u64))
            .expect("a compiled model");
        assert!(compared > 1000, "{name}: {compared} values compared");
    }
}

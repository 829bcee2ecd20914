//! The tapes of every shipped spec, evaluated by the interpreter and as
//! native code (`launcher_jit`, where it is made: the quick tier's and the
//! optimized tier's), equal the compiled model bit for bit: every
//! function, in every phase, at random
//! states, times and parameter values (two NaNs count as equal). The
//! generated code is compared as it is; through [`Model`], which writes
//! the rows and columns of frozen coordinates of the Hessian and the
//! Jacobians itself, those entries are the same numbers.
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
use launcher_jit::{Native, Tier};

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

/// The outputs of `f` of `$m` (a [`Model`] or its `dyn Equations`, which
/// have the same functions), flattened in tape order; `$n` coordinates,
/// `$outputs` outputs and `$events` events.
macro_rules! evaluate {
    ($m:expr, $f:expr, $t:expr, $q:expr, $qd:expr, $n:expr, $outputs:expr, $events:expr) => {{
        let (m, t, q, qd, n) = ($m, $t, $q, $qd, $n);
        let mut a = vec![f64::NAN; n * n];
        let mut v = vec![f64::NAN; n];
        match $f {
            Function::MassMatrix => {
                m.mass_matrix(t, q, &mut a);
                a
            }
            Function::Rhs => {
                m.rhs(t, q, qd, &mut v);
                v
            }
            Function::MassMatrixRhs => {
                m.mass_matrix_rhs(t, q, qd, &mut a, &mut v);
                a.extend(v);
                a
            }
            Function::PotentialGradient => {
                m.potential_gradient(t, q, &mut v);
                v
            }
            Function::PotentialHessian => {
                m.potential_hessian(t, q, &mut a);
                a
            }
            Function::RhsJacobianQ => {
                m.rhs_jacobian_q(t, q, qd, &mut a);
                a
            }
            Function::RhsJacobianQd => {
                m.rhs_jacobian_qd(t, q, qd, &mut a);
                a
            }
            Function::KineticEnergy => vec![m.kinetic_energy(t, q, qd)],
            Function::PotentialEnergy => vec![m.potential_energy(t, q)],
            Function::Dissipation => vec![m.dissipation(t, q, qd)],
            Function::GeneralizedForces => {
                m.generalized_forces(t, q, qd, &mut v);
                v
            }
            Function::Outputs => {
                let mut out = vec![f64::NAN; $outputs];
                m.outputs(t, q, qd, &mut out);
                out
            }
            Function::Events => {
                let mut out = vec![f64::NAN; $events];
                m.events(t, q, qd, &mut out);
                out
            }
        }
    }};
}

/// The outputs of `f` of the generated code itself (the model's
/// equations, without the model's rule for frozen coordinates).
fn generated(m: &mut Model, f: Function, t: f64, q: &[f64], qd: &[f64]) -> Vec<f64> {
    let (n, outputs, events) = (m.dim(), m.n_outputs(), m.n_events());
    evaluate!(m.equations_mut(), f, t, q, qd, n, outputs, events)
}

/// The outputs of `f` of the compiled model, through [`Model`].
fn compiled(m: &mut Model, f: Function, t: f64, q: &[f64], qd: &[f64]) -> Vec<f64> {
    let (n, outputs, events) = (m.dim(), m.n_outputs(), m.n_events());
    evaluate!(m, f, t, q, qd, n, outputs, events)
}

/// Whether entry `k` of `f`'s outputs is one that [`Model`] writes itself
/// for a coordinate frozen now: a row or column of the Hessian or of a
/// Jacobian.
fn set_by_the_model(m: &Model, f: Function, k: usize) -> bool {
    let n = m.dim();
    let square = matches!(
        f,
        Function::PotentialHessian | Function::RhsJacobianQ | Function::RhsJacobianQd
    );
    square && (m.frozen().contains(&(k / n)) || m.frozen().contains(&(k % n)))
}

fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

/// Compares the tapes of `lw` with the compiled model `m`, through the
/// plain tape walk and through the interpreter's program.
fn compare(lw: &Lowered, mut m: Model, seed: u64) -> usize {
    let tapes: ModelTapes = codegen::emit::tapes(&lw.cas, &lw.model);
    let info = &lw.model.info;
    let name = &info.name;
    assert_eq!(m.dim(), lw.model.dim(), "{name}: coordinates");
    let dims = Dims {
        params: info.params.len(),
        pre: tapes.n_pre(),
        coords: m.dim(),
    };
    let programs: Vec<Vec<Program>> = tapes
        .phases
        .iter()
        .map(|ph| ph.iter().map(|t| Program::new(t, dims)).collect())
        .collect();
    // Native code of both tiers, `A` and `S` of `MassMatrixRhs` into two
    // arrays as the model calls it.
    let natives: Vec<Vec<Vec<Native>>> = tapes
        .phases
        .iter()
        .map(|ph| {
            Function::ALL
                .iter()
                .map(|&f| {
                    let split = match f {
                        Function::MassMatrixRhs => dims.coords * dims.coords,
                        _ => usize::MAX,
                    };
                    (Tier::ALL.iter())
                        .filter_map(|&tier| {
                            let native = Native::compile_tier(&ph[f.index()], dims, split, tier);
                            assert_eq!(native.is_ok(), cfg!(target_arch = "x86_64"), "{native:?}");
                            native.ok()
                        })
                        .collect()
                })
                .collect()
        })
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
        // with the phase below, all groups in their first phase; the model
        // refuses to set them): they keep their defaults, which are that
        // state.
        let params: Vec<f64> = (info.params.iter())
            .map(|p| match (set, p.default) {
                _ if p.is_switch() => p.default,
                (0, d) => d,
                (_, 0.0) => rng.unit(),
                (_, d) => d * rng.uniform(0.8, 1.2),
            })
            .collect();
        for (p, &v) in info.params.iter().zip(&params) {
            if !p.is_switch() {
                m.set_param(&p.name, v).unwrap();
            }
        }
        let pre = tapes.precompute_values(&params);
        let none = Inputs {
            params: &params,
            pre: &[],
            t: 0.0,
            q: &[],
            qd: &[],
        };
        let mut pre2 = vec![f64::NAN; tapes.n_pre()];
        pre_program.eval(&none, &mut work, &mut pre2);
        assert!(pre.iter().zip(&pre2).all(|(a, b)| same(*a, *b)));
        for phase in 0..lw.model.phases.len() {
            m.set_phase(phase);
            assert_eq!(
                m.params(),
                params,
                "{name}: the parameters in phase {phase}"
            );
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
                    let want = generated(&mut m, f, t, &q, &qd);
                    // Through the model, the same bits, but for the rows
                    // and columns of the frozen coordinates that it writes
                    // itself (identity rows of the Hessian, zero rows and
                    // columns of the Jacobians): there the same values, up
                    // to the sign of a zero.
                    let through_model = compiled(&mut m, f, t, &q, &qd);
                    assert_eq!(through_model.len(), want.len());
                    for (k, (x, y)) in through_model.iter().zip(&want).enumerate() {
                        assert!(
                            same(*x, *y) || (set_by_the_model(&m, f, k) && x == y),
                            "{name}, phase {phase}, {f}[{k}]: model {x:e}, generated code {y:e}"
                        );
                    }
                    let tape = tapes.get(phase, f);
                    let mut got = vec![f64::NAN; tape.outputs];
                    tape.eval(&inputs, &mut slots, &mut got);
                    let mut fast = vec![f64::NAN; tape.outputs];
                    programs[phase][f.index()].eval(&inputs, &mut work, &mut fast);
                    // The native code of each tier, or (where none is
                    // made) the program's outputs again.
                    let codes = &natives[phase][f.index()];
                    let mut native = vec![fast.clone(); codes.len().max(1)];
                    for (code, native) in codes.iter().zip(&mut native) {
                        let mut input = params.clone();
                        input.extend(&pre);
                        input.push(t);
                        input.extend(&q);
                        input.extend(&qd);
                        let (first, second) = native.split_at_mut(code.split());
                        code.call(&input, first, second);
                    }
                    assert_eq!(got.len(), want.len(), "{name} {f}: outputs");
                    for k in 0..want.len() {
                        for (j, native) in native.iter().enumerate() {
                            assert!(
                                same(got[k], want[k])
                                    && same(fast[k], want[k])
                                    && same(native[k], want[k]),
                                "{name}, phase {phase}, {f}[{k}]: compiled {:e} ({:#x}), tape \
                                 {:e} ({:#x}), program {:e}, native ({}) {:e} ({:#x}) at t = \
                                 {t}, q = {q:?}, qd = {qd:?}, params = {params:?}",
                                want[k],
                                want[k].to_bits(),
                                got[k],
                                got[k].to_bits(),
                                fast[k],
                                codes
                                    .get(j)
                                    .map_or("none made".into(), |c| c.tier().to_string()),
                                native[k],
                                native[k].to_bits(),
                            );
                        }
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
        let m = launcher::models::open(name).expect("a compiled model");
        let compared = compare(&lw, m, 0x7a9e + k as u64);
        assert!(compared > 1000, "{name}: {compared} values compared");
    }
}

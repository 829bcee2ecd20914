//! One evaluation of the generated launcher functions in the phase `ramp`
//! at a realistic state (the middle of the rocket's travel in a default
//! launch): `A + S` (`mass_matrix_rhs`), `dV/dq` (`potential_gradient`) and
//! the two Jacobians of `S` (`rhs_jacobian_q` + `rhs_jacobian_qd`); and
//! A + S of the same spec derived in-process and run on its tapes
//! (`launcher::spec_model`), as optimized native code (`spec_jit_*`:
//! compiled before, what the default engine switches to once its
//! background thread has compiled it), as quick native code
//! (`spec_quick_*`: what the default engine runs in between) and on the
//! interpreter (`spec_interp_*`).
//!
//! `cargo bench --bench model_eval`

mod common;

use std::hint::black_box;
use std::sync::Arc;

use common::{mid_ramp_state, N, PHASE_RAMP};
use criterion::{criterion_group, criterion_main, Criterion};
use launcher::core::{derivative, solve, solve_linear, Model, State};
use launcher::models::launcher as lm;
use launcher::spec_model::{self, Compiled, Engine, SpecEquations, Tier};

fn bench(c: &mut Criterion) {
    let (t, q, qd) = mid_ramp_state();
    eprintln!("state (phase ramp): t = {t:.4} s, q = {q:?}, qd = {qd:?}");
    let mut m = lm::model();
    m.set_phase(PHASE_RAMP);
    let mut g = c.benchmark_group("launcher_ramp");
    g.bench_function("mass_matrix_rhs", |b| {
        let mut a = [0.0; N * N];
        let mut s = [0.0; N];
        b.iter(|| {
            m.mass_matrix_rhs(black_box(t), black_box(&q), black_box(&qd), &mut a, &mut s);
            black_box((&a, &s));
        })
    });
    // The same A + S of the spec derived in-process
    // (`launcher::spec_model`), as optimized and quick native code and on
    // the interpreter: bit for bit the numbers above.
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("model-spec/launcher.toml");
    let y = State::new(&q, &qd);
    let mut models = Vec::new();
    for (label, engine) in [("jit", Engine::Native), ("interp", Engine::Interpreter)] {
        let sm = spec_model::load_with(&path, engine).expect("the launcher spec loads");
        let native = spec_model::compiled(&sm).is_some_and(|c| c.is_native());
        assert_eq!(native, engine == Engine::Native, "{label}");
        models.push((label, sm));
    }
    // A tiered model without its background thread, every function's
    // quick code made.
    let spec = codegen::spec::load(&path).expect("the launcher spec loads");
    let lowered = codegen::lower::lower(&spec, "model-spec/launcher.toml").expect("it lowers");
    let c = Arc::new(Compiled::with_engine(lowered, Engine::Tiered));
    for (s, f) in c.background_order() {
        assert!(c.quick(s, f).is_some(), "{f}: {:?}", c.note());
        assert_eq!(c.tier(s, f), Some(Tier::Quick));
    }
    models.insert(1, ("quick", Model::new(SpecEquations::new(c))));
    for (label, mut sm) in models {
        assert_eq!(sm.dim(), N);
        sm.set_phase(PHASE_RAMP);
        g.bench_function(format!("spec_{label}_mass_matrix_rhs"), |b| {
            let mut a = [0.0; N * N];
            let mut s = [0.0; N];
            b.iter(|| {
                sm.mass_matrix_rhs(black_box(t), black_box(&q), black_box(&qd), &mut a, &mut s);
                black_box((&a, &s));
            })
        });
        g.bench_function(format!("spec_{label}_derivative_incl_solve"), |b| {
            let mut dy = State::zeros(N);
            b.iter(|| {
                derivative(&mut sm, black_box(t), black_box(&y), &mut dy).unwrap();
                black_box(&dy);
            })
        });
    }
    g.bench_function("mass_matrix", |b| {
        let mut a = [0.0; N * N];
        b.iter(|| {
            m.mass_matrix(black_box(t), black_box(&q), &mut a);
            black_box(&a);
        })
    });
    g.bench_function("potential_gradient", |b| {
        let mut gr = [0.0; N];
        b.iter(|| {
            m.potential_gradient(black_box(t), black_box(&q), &mut gr);
            black_box(&gr);
        })
    });
    g.bench_function("rhs_jacobians_q_qd", |b| {
        let mut jq = [0.0; N * N];
        let mut jqd = [0.0; N * N];
        b.iter(|| {
            m.rhs_jacobian_q(black_box(t), black_box(&q), black_box(&qd), &mut jq);
            m.rhs_jacobian_qd(black_box(t), black_box(&q), black_box(&qd), &mut jqd);
            black_box((&jq, &jqd));
        })
    });
    // What an integrator pays per right-hand-side evaluation: A + S, then
    // the solve of A q'' = S (Cholesky, LU fallback).
    g.bench_function("derivative_incl_solve", |b| {
        let mut dy = State::zeros(N);
        b.iter(|| {
            derivative(&mut m, black_box(t), black_box(&y), &mut dy).unwrap();
            black_box(&dy);
        })
    });
    // The solve alone, on A and S at that state, to split the figure above.
    let (mut a, mut s) = ([0.0; N * N], [0.0; N]);
    m.mass_matrix_rhs(t, &q, &qd, &mut a, &mut s);
    let (mut x, mut work) = ([0.0; N], [0.0; N * N + N]);
    g.bench_function("solve_linear_cholesky", |b| {
        b.iter(|| {
            let method = solve_linear(N, black_box(&a), black_box(&s), &mut x, &mut work);
            black_box(&x);
            method
        })
    });
    g.bench_function("solve_lu", |b| {
        b.iter(|| {
            let ok = solve::solve_lu(N, black_box(&a), black_box(&s), &mut x, &mut work);
            black_box(&x);
            ok
        })
    });
    // The elementary-function floor of A + S: its 8 calls are the sine and
    // cosine of 4 angles (roll, pitch, and the slopes of the ramp's centre
    // and of the rocket, which depend on u and xi).
    let angles = [q[1], q[2], -0.4 * q[4], -0.5 * q[4] * (1.0 + q[3])];
    g.bench_function("libm_4_sin_4_cos", |b| {
        b.iter(|| {
            let x = black_box(angles);
            let mut acc = 0.0;
            for v in x {
                acc += v.sin() + v.cos();
            }
            black_box(acc)
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

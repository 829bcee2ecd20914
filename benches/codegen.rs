//! The code generator in-process, for the launcher and each textbook spec.
//!
//! Per spec (`codegen/<model>/...`):
//! * `generate`: `codegen::lower::generate` = read the file + parse +
//!   lower (derivation of Lagrange's equations) + emit, what `build.rs` does
//!   per spec;
//! * `parse`: `codegen::spec::parse` of the text (TOML + validation);
//! * `lower`: `codegen::lower::lower` of the parsed spec (the derivation);
//! * `emit`: `codegen::emit::emit_model` (the tapes of CSE, operation
//!   counts, the bodies written as text, the items around them built as
//!   token streams and laid out by `prettyplease`);
//! * `spec_model_load`: `launcher::spec_model::load_with`, a model ready
//!   to run on its tapes without a rebuild (read + parse + lower + tapes +
//!   the interpreter's programs + native code for the functions of a
//!   launch, compiled on all cores: `Engine::Native`);
//!   `spec_model_load_interp` the same without native code, which is also
//!   what the default engine (`Engine::Tiered`) waits for before a run
//!   starts (its native code is compiled on a thread of its own meanwhile);
//! * `jit_compile_all_one_thread`: the native code alone, every function of
//!   every phase compiled one after the other on one thread
//!   (`launcher_jit::Native::compile`, the optimized tier);
//!   `jit_compile_all_one_thread_quick` the same as quick code
//!   (`launcher_jit::Tier::Quick`);
//! * `tiered_until_first_phase_quick` and `..._optimized` (the launcher
//!   only): from the start of a load on the default engine
//!   (`Engine::Tiered`) until every function of a launch
//!   (`spec_model::LAUNCH`) of the first phase runs as quick code (or
//!   better), resp. as optimized code, compiled by the background thread
//!   (polled every 50 us; the thread is let go of and gone before the next
//!   load);
//! * `format_whole_output`: for comparison, what formatting the whole
//!   output with `syn` + `prettyplease` would cost (parse the text, unparse),
//!   the bodies included, which emission writes as text instead.
//!
//! `cargo bench --bench codegen`

use std::hint::black_box;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use codegen::tape::Dims;
use criterion::{criterion_group, criterion_main, Criterion};
use launcher::spec_model::{self, Engine, Tier, LAUNCH};
use launcher_jit::Native;

const SPECS: [&str; 5] = [
    "launcher",
    "pendulum",
    "spring_mass_damper",
    "double_pendulum",
    "cart_pole",
];

fn bench(c: &mut Criterion) {
    for name in SPECS {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("model-spec")
            .join(format!("{name}.toml"));
        let label = format!("model-spec/{name}.toml");
        let text = std::fs::read_to_string(&path).expect("spec");
        let spec = codegen::spec::parse(&text, &label).expect("parse");
        let lowered = codegen::lower::lower(&spec, &label).expect("lower");
        let (code, stats) = codegen::emit::emit_model(&lowered.cas, &lowered.model);
        let as_fn = stats
            .functions
            .iter()
            .filter(|f| f.function == Some(codegen::emit::Function::MassMatrixRhs))
            .map(|f| format!("{}: {} -> {}", f.phase, f.before.total(), f.after.total()))
            .collect::<Vec<_>>()
            .join(", ");
        eprintln!(
            "{name}: {} bytes of code, {} CAS nodes, A+S ops (no CSE -> CSE) {as_fn}",
            code.len(),
            lowered.cas.len()
        );

        let mut g = c.benchmark_group(format!("codegen/{name}"));
        g.warm_up_time(Duration::from_secs(1));
        g.measurement_time(Duration::from_secs(3));
        if name == "launcher" {
            g.sample_size(50);
        }
        g.bench_function("generate", |b| {
            b.iter(|| black_box(codegen::lower::generate(black_box(&path), &label).unwrap()))
        });
        g.bench_function("parse", |b| {
            b.iter(|| black_box(codegen::spec::parse(black_box(&text), &label).unwrap()))
        });
        g.bench_function("lower", |b| {
            b.iter(|| black_box(codegen::lower::lower(black_box(&spec), &label).unwrap()))
        });
        g.bench_function("emit", |b| {
            b.iter(|| {
                black_box(codegen::emit::emit_model(
                    black_box(&lowered.cas),
                    &lowered.model,
                ))
            })
        });
        // A model ready to run from the spec file: read, derive, the tapes
        // and their programs (`launcher::spec_model::load_with`).
        // With native code for the functions of a launch compiled before
        // (on all cores), and on the interpreter alone.
        for (label, engine) in [("", Engine::Native), ("_interp", Engine::Interpreter)] {
            g.bench_function(format!("spec_model_load{label}"), |b| {
                b.iter(|| black_box(spec_model::load_with(black_box(&path), engine).unwrap()))
            });
        }
        // The native code alone: every function of every phase compiled on
        // one thread (`launcher_jit::Native::compile`).
        let tapes = codegen::emit::tapes(&lowered.cas, &lowered.model);
        let dims = Dims {
            params: lowered.model.info.params.len(),
            pre: tapes.n_pre(),
            coords: lowered.model.dim(),
        };
        let (count, instrs) =
            (tapes.phases.iter().flatten()).fold((0, 0), |(c, i), t| (c + 1, i + t.instrs.len()));
        eprintln!("{name}: {count} functions, {instrs} instructions");
        for (label, tier) in [("", Tier::Optimized), ("_quick", Tier::Quick)] {
            g.bench_function(format!("jit_compile_all_one_thread{label}"), |b| {
                b.iter(|| {
                    for t in tapes.phases.iter().flatten() {
                        let n = Native::compile_tier(black_box(t), dims, usize::MAX, tier);
                        black_box(n.unwrap());
                    }
                })
            });
        }
        if name == "launcher" {
            for tier in Tier::ALL {
                g.bench_function(format!("tiered_until_first_phase_{tier}"), |b| {
                    b.iter_custom(|iters| {
                        (0..iters)
                            .map(|_| until_first_phase_runs(&path, tier))
                            .sum()
                    })
                });
            }
        }
        g.bench_function("format_whole_output", |b| {
            b.iter(|| {
                let file = syn::parse_file(black_box(&code)).unwrap();
                black_box(prettyplease::unparse(&file))
            })
        });
        g.finish();
    }
}

/// From the start of a load of the spec at `path` on the tiered engine
/// until every function of a launch of its first phase runs as code of
/// `tier` or better; the background thread is gone before this returns.
fn until_first_phase_runs(path: &std::path::Path, tier: Tier) -> Duration {
    let poll = Duration::from_micros(50);
    let start = Instant::now();
    let sm = spec_model::load_with(path, Engine::Tiered).unwrap();
    let c = spec_model::compiled(&sm).unwrap().clone();
    while !LAUNCH.iter().all(|&f| c.tier(0, f) >= Some(tier)) {
        std::thread::sleep(poll);
    }
    let took = start.elapsed();
    // Dropped, the spec is let go of by the thread after the function it
    // compiles.
    let weak = Arc::downgrade(&c);
    drop((c, sm));
    while weak.strong_count() > 0 {
        std::thread::sleep(poll);
    }
    took
}

criterion_group!(benches, bench);
criterion_main!(benches);

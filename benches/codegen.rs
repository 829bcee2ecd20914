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
//!   (`launcher_jit::Native::compile`);
//! * `format_whole_output`: for comparison, what formatting the whole
//!   output with `syn` + `prettyplease` would cost (parse the text, unparse),
//!   the bodies included, which emission writes as text instead.
//!
//! `cargo bench --bench codegen`

use std::hint::black_box;
use std::path::PathBuf;
use std::time::Duration;

use codegen::tape::Dims;
use criterion::{criterion_group, criterion_main, Criterion};
use launcher::spec_model::{self, Engine};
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
        g.bench_function("jit_compile_all_one_thread", |b| {
            b.iter(|| {
                for t in tapes.phases.iter().flatten() {
                    black_box(Native::compile(black_box(t), dims, usize::MAX).unwrap());
                }
            })
        });
        g.bench_function("format_whole_output", |b| {
            b.iter(|| {
                let file = syn::parse_file(black_box(&code)).unwrap();
                black_box(prettyplease::unparse(&file))
            })
        });
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);

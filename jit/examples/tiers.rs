//! The two tiers of native code side by side on one spec: the time to
//! compile every function of every phase on one thread, the bytes of code,
//! and one evaluation of `A + S` of the second phase (the first if there is
//! one only) near the spec's start state with its default parameters.
//!
//! ```sh
//! cargo run --release -p launcher-jit --example tiers -- model-spec/launcher.toml 15
//! ```
//!
//! The tiers are interleaved round by round (a busy machine slows both
//! alike); each figure is a minimum: of the whole pass over the functions,
//! and of each function's compilation summed; of batches of calls of
//! `A + S`. The results of the tiers are compared bit for bit too.

use std::hint::black_box;
use std::time::{Duration, Instant};

use codegen::emit::Function;
use codegen::tape::Dims;
use launcher_jit::{Native, Tier};

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}

fn run() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .ok_or("usage: tiers SPEC.toml [ROUNDS] (ROUNDS: a whole number, 7 if not given)")?;
    let rounds: usize = match args.next() {
        None => 7,
        Some(r) => r.parse().ok().filter(|&r| r > 0).ok_or(format!(
            "ROUNDS: expected a whole number above 0, not {r:?}"
        ))?,
    };
    let spec = codegen::spec::load(path.as_ref()).map_err(|e| e.to_string())?;
    let lowered = codegen::lower::lower(&spec, &path).map_err(|e| e.to_string())?;
    let tapes = codegen::emit::tapes(&lowered.cas, &lowered.model);
    let info = &lowered.model.info;
    let dims = Dims {
        params: info.params.len(),
        pre: tapes.n_pre(),
        coords: lowered.model.dim(),
    };
    let all: Vec<_> = tapes.phases.iter().flatten().collect();
    let instrs: usize = all.iter().map(|t| t.instrs.len()).sum();
    println!(
        "{path}: {} functions, {instrs} instructions; {rounds} rounds",
        all.len()
    );
    // Per tier: the minimum of each function's compile time, of a whole
    // pass, and the bytes of code.
    let mut per_function = vec![vec![Duration::MAX; all.len()]; 2];
    let mut pass = [Duration::MAX; 2];
    let mut bytes = [0; 2];
    for _ in 0..rounds {
        for (i, tier) in Tier::ALL.into_iter().enumerate() {
            let start = Instant::now();
            bytes[i] = 0;
            for (k, t) in all.iter().enumerate() {
                let n =
                    Native::compile_tier(t, dims, usize::MAX, tier).map_err(|e| e.to_string())?;
                per_function[i][k] = per_function[i][k].min(n.compile_time());
                bytes[i] += n.code_size();
                black_box(n);
            }
            pass[i] = pass[i].min(start.elapsed());
        }
    }
    // A + S at the start state.
    let set = 1.min(tapes.phases.len() - 1);
    let params: Vec<f64> = info.params.iter().map(|p| p.default).collect();
    let pre = tapes.precompute_values(&params);
    // Off the start state a little (no coordinate at zero, where an
    // elementary function may take a short way), moving.
    let step = |k: usize| 0.01 * (k + 1) as f64;
    let q: Vec<f64> = (info.coordinates.iter().enumerate())
        .map(|(k, c)| c.guess + step(k))
        .collect();
    let qd: Vec<f64> = (info.coordinates.iter().enumerate())
        .map(|(k, c)| c.start_rate + 10.0 * step(k))
        .collect();
    let mut input: Vec<f64> = params.iter().chain(&pre).copied().collect();
    input.push(0.0);
    input.extend(q.iter().chain(&qd));
    let tape = tapes.get(set, Function::MassMatrixRhs);
    let n2 = dims.coords * dims.coords;
    let codes = Tier::ALL.map(|tier| Native::compile_tier(tape, dims, n2, tier));
    let mut outs = Vec::new();
    let mut per_call = [f64::INFINITY; 2];
    const BATCH: u32 = 500;
    for _ in 0..400 {
        for (i, code) in codes.iter().enumerate() {
            let code = code.as_ref().map_err(|e| e.to_string())?;
            let (mut a, mut s) = (vec![0.0; n2], vec![0.0; dims.coords]);
            let start = Instant::now();
            for _ in 0..BATCH {
                code.call(black_box(&input), &mut a, &mut s);
                black_box((&a, &s));
            }
            let ns = start.elapsed().as_secs_f64() * 1e9 / f64::from(BATCH);
            per_call[i] = per_call[i].min(ns);
            if outs.len() < 2 {
                a.extend(s);
                outs.push(a);
            }
        }
    }
    let same = (outs[0].iter().zip(&outs[1]))
        .all(|(x, y)| x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()));
    for (i, tier) in Tier::ALL.into_iter().enumerate() {
        let sum: Duration = per_function[i].iter().sum();
        println!(
            "{tier:>9} ({}): compile all {:.1} ms (a pass; {:.1} ms summed over the functions), \
             {} bytes of code; A + S of set {set} {:.0} ns",
            tier.settings()
                .map(|(k, v)| format!("{k} = {v}"))
                .join(", "),
            pass[i].as_secs_f64() * 1e3,
            sum.as_secs_f64() * 1e3,
            bytes[i],
            per_call[i],
        );
    }
    println!(
        "quick / optimized: compile {:.2}x, A + S {:.2}x; the same bits: {same}",
        pass[0].as_secs_f64() / pass[1].as_secs_f64(),
        per_call[0] / per_call[1],
    );
    if !same {
        return Err("the tiers' A + S differ".into());
    }
    Ok(())
}

//! Cost of the code generator and of the generated code as the model grows:
//! an n-link planar pendulum chain on a cart, n = 1 .. 20.
//!
//! The model (spec text from [`chain_spec`], in the language of
//! `model-spec/README.md`): a cart of mass `M` on the ground x axis
//! (coordinate `x`) with a viscous damper `b` (so the dissipation terms are
//! exercised), and hanging from it a chain of n uniform rods (mass `m_k`,
//! length `l_k`, centre at mid-length, inertia `m_k l_k^2 / 12` about the
//! centre), gravity `g` along +z (ground z points down), all in the x-z
//! plane. Coordinates: `x`, then the joint angles `th_1 .. th_n`.
//!
//! Frames (`--frames`, default `relative`):
//! * `relative`: frames chained. Frame `link_k` has parent `link_{k-1}`
//!   (`cart` for k = 1), its origin at the end of the previous rod,
//!   `[0, 0, l_{k-1}]`, and the rotation `R_y(th_k)`: `th_k` is the angle
//!   of rod k relative to rod k-1 (`th_1` from the downward vertical). The
//!   CAS composes the n rotations.
//! * `absolute`: frames chained as above, but the rotation of `link_k` is
//!   `R_y(th_k - th_{k-1})`, so `th_k` is the absolute angle of rod k from
//!   the vertical (as `model-spec/double_pendulum.toml` does).
//! * `ground`: every link frame hangs from `ground`, its origin written out
//!   as `[x + sum l_j sin th_j, 0, sum l_j cos th_j]`, rotation `R_y(th_k)`
//!   with absolute angles: the cheapest formulation, no composed rotations.
//!
//! For each n: the spec text is parsed and lowered (the derivation of
//! Lagrange's equations) and emitted, several times (median); the operation
//! counts of `mass_matrix_rhs` (A and S) before and after CSE and the size
//! of the generated module are recorded; then the module is written into a
//! small cargo package under `--work-dir` (default `target/scaling`,
//! git-ignored) that depends on `launcher-core` by path: a library holding
//! the model and a binary that times `mass_matrix_rhs` in a loop. All
//! packages share one target directory and the repository's `Cargo.lock`;
//! the dependencies are built once first, so the timed `cargo build
//! --release` of a package compiles only the generated crate (library:
//! every public function of the model; binary: the `#[inline]` functions it
//! calls, `mass_matrix_rhs` among them).
//!
//! The packages are compiled for this machine's CPU (`--target-cpu native`,
//! as the peers of `BENCHMARKS.md` are, `-march=native`): on a core with
//! AVX the three-operand instructions leave out the register copies that
//! SSE2's two-operand ones need (41 % of the instructions of A + S at
//! n = 14), so the function stays in the decoded-op cache to larger n.
//! `--target-cpu x86-64` compiles for the portable baseline instead.
//!
//! On the 2-core machine of `BENCHMARKS.md` the compile of n = 20 takes about 20 s (37 s with
//! `--piece-ops 100000000`, no function split into pieces) and the full run about 2.5 minutes.
//!
//! Output: a table on stdout, a CSV (`--csv`), a log-log SVG plot
//! (`--svg`), and least-squares exponents of the op counts and derive time
//! against n on log-log axes for n >= 4.
//!
//! ```text
//! cargo run --release --example scaling                      # n = 1 .. 20, about 18 min
//! cargo run --release --example scaling -- --compile-timeout 600   # also compile n = 20 (+6 min)
//! cargo run --release --example scaling -- --max-n 8         # a subset
//! cargo run --release --example scaling -- --no-compile      # codegen only
//! cargo run --release --example scaling -- --print-spec 3    # the spec for n = 3
//! cargo run --release --example scaling -- --from-csv t.csv  # re-plot a table
//! ```

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{anyhow, bail, Context, Result};
use clap::{Parser, ValueEnum};
use codegen::cas::{Id, Node, SymKind};
use codegen::emit::Function;
use codegen::tape::{Bind, Op, Operand, Tape};
use plotters::prelude::*;

/// How the link frames are declared.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Frames {
    /// Chained frames, relative joint angles.
    Relative,
    /// Chained frames, absolute angles (rotation by the difference).
    Absolute,
    /// Every link frame on the ground, origins written out, absolute angles.
    Ground,
}

/// [`codegen::lower::Chains`] as a command-line value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum ChainsArg {
    /// The derivation with fewer operations.
    Cheaper,
    /// In the coordinates.
    Direct,
    /// In the chain's absolute angles.
    Absolute,
}

impl From<ChainsArg> for codegen::lower::Chains {
    fn from(c: ChainsArg) -> Self {
        match c {
            ChainsArg::Cheaper => Self::Cheaper,
            ChainsArg::Direct => Self::Direct,
            ChainsArg::Absolute => Self::Absolute,
        }
    }
}

/// Independent scalar additions and multiplications per ns: 12 lanes of
/// `x = x * m + a` and `x = (x + a) * m`, each lane's operations depending
/// only on its own (the compiled loop is 12 `mulsd` and 12 `addsd`); and ns
/// per call of `sin` and of `cos` (calls independent of each other). The
/// best of 200 runs of about 1 to 3 ms (those no other process
/// interrupted, on a shared machine).
fn throughput() -> (f64, f64, f64) {
    use std::hint::black_box;
    const LANES: usize = 12;
    let iters = 200_000u64;
    let mut best = (0.0f64, f64::INFINITY, f64::INFINITY);
    for _ in 0..200 {
        let m = black_box(0.999_999_9);
        let a = black_box(1e-7);
        let mut x = [0.0f64; LANES];
        for (k, v) in x.iter_mut().enumerate() {
            *v = black_box(k as f64 * 0.01);
        }
        let t0 = Instant::now();
        for _ in 0..iters {
            // Neighbouring lanes in two different forms: with all lanes
            // alike, LLVM packs pairs of them into one SSE2 operation.
            for k in (0..LANES).step_by(2) {
                x[k] = x[k] * m + a;
                x[k + 1] = (x[k + 1] + a) * m;
            }
        }
        let dt = t0.elapsed().as_secs_f64();
        black_box(x);
        let per_ns = (2 * LANES) as f64 * iters as f64 / (dt * 1e9);
        let calls = 100_000u64;
        let time_call = |f: fn(f64) -> f64| {
            let mut x = black_box(0.1f64);
            let mut acc = 0.0;
            let t0 = Instant::now();
            for _ in 0..calls {
                acc += f(black_box(x));
                x += 1e-7;
            }
            black_box(acc);
            t0.elapsed().as_secs_f64() * 1e9 / calls as f64
        };
        let sin = time_call(f64::sin);
        let cos = time_call(f64::cos);
        best = (best.0.max(per_ns), best.1.min(sin), best.2.min(cos));
    }
    best
}

#[derive(Debug, Parser)]
#[command(about = "Cost of codegen and generated code for an n-link pendulum chain on a cart")]
struct Args {
    /// Smallest number of links.
    #[arg(long, default_value_t = 1)]
    min_n: usize,
    /// Largest number of links.
    #[arg(long, default_value_t = 20)]
    max_n: usize,
    /// How the link frames are declared.
    #[arg(long, value_enum, default_value_t = Frames::Relative)]
    frames: Frames,
    /// How chains of frames are derived (`codegen::lower::Chains`):
    /// `cheaper` (the default of lowering) keeps the derivation with fewer
    /// operations, `direct` derives in the coordinates as before the chain
    /// formulation, `absolute` in the chain's absolute angles.
    #[arg(long, value_enum, default_value_t = ChainsArg::Cheaper)]
    chains: ChainsArg,
    /// Measure this machine's scalar throughput (independent additions and
    /// multiplications per ns, ns per sine or cosine) for the op-count
    /// floor of `BENCHMARKS.md`, and exit.
    #[arg(long)]
    throughput: bool,
    /// Do not measure: read the table from this CSV (as written by an
    /// earlier run) and redo the fits, the plot and the CSV.
    #[arg(long, value_name = "FILE")]
    from_csv: Option<PathBuf>,
    /// Print the spec for this n and exit.
    #[arg(long, value_name = "N")]
    print_spec: Option<usize>,
    /// Write, for every n, A + S of the first phase for
    /// `scripts/cse_vs_sympy.py` into this folder and exit: the equations
    /// as a SymPy expression DAG (`chain<n>_dag.py`, parameter-only
    /// subexpressions as the symbols `c_<k>` the generated code reads them
    /// as) and our tape of `mass_matrix_rhs` as assignments
    /// (`chain<n>_tape.txt`).
    #[arg(long, value_name = "DIR")]
    sympy_dir: Option<PathBuf>,
    /// Skip the compile and evaluation of the generated code.
    #[arg(long)]
    no_compile: bool,
    /// Compile and evaluate only up to this n (codegen is measured for all).
    #[arg(long, value_name = "N")]
    compile_max_n: Option<usize>,
    /// Split generated functions into pieces of about this many operations
    /// (`codegen::emit::EmitOptions::piece_ops`; a huge value: no split).
    #[arg(long, value_name = "OPS", default_value_t = codegen::emit::EmitOptions::default().piece_ops)]
    piece_ops: usize,
    /// The CPU the generated code is compiled for (rustc's `-C
    /// target-cpu`): `native` (the default) as the peers of `BENCHMARKS.md`
    /// are compiled (`-march=native`), or `x86-64` for the portable
    /// baseline a plain `cargo build` makes. Either gives the same bits:
    /// rustc contracts no multiply and add into a fused one whatever the
    /// CPU. Each CPU has a target directory of its own under `--work-dir`.
    #[arg(long, value_name = "CPU", default_value = "native")]
    target_cpu: String,
    /// Give up on a compile after this many seconds (and on larger n).
    #[arg(long, value_name = "S", default_value_t = 300.0)]
    compile_timeout: f64,
    /// Time budget of the repetitions of derive and emit per n [s]
    /// (at least 3, at most 15 repetitions each).
    #[arg(long, value_name = "S", default_value_t = 1.0)]
    rep_budget: f64,
    /// Folder of the generated packages and their shared target directory.
    #[arg(long, value_name = "DIR", default_value = "target/scaling")]
    work_dir: PathBuf,
    /// CSV of the table.
    #[arg(
        long,
        value_name = "FILE",
        default_value = "target/scaling/scaling.csv"
    )]
    csv: PathBuf,
    /// Log-log plot (SVG).
    #[arg(
        long,
        value_name = "FILE",
        default_value = "target/scaling/scaling.svg"
    )]
    svg: PathBuf,
}

/// The spec of an n-link chain on a cart (see the module docs).
fn chain_spec(n: usize, frames: Frames) -> String {
    let mut s = String::new();
    let w = &mut s;
    let _ = writeln!(
        w,
        "# Generated by examples/scaling.rs: a cart with a damper carrying a chain of {n} \
         uniform rods\n# in the x-z plane (z down), frames `{frames:?}` (see the example's docs).\n"
    );
    let _ = writeln!(w, "[model]\nname = \"chain{n}\"");
    let _ = writeln!(
        w,
        "description = \"{n}-link pendulum chain (uniform rods) on a damped cart\"\n"
    );
    let _ = writeln!(w, "[parameters]");
    let _ = writeln!(
        w,
        "M = {{ value = 2.0, unit = \"kg\", description = \"cart mass\" }}"
    );
    let _ = writeln!(
        w,
        "b = {{ value = 0.5, unit = \"N s/m\", description = \"viscous damping of the cart\" }}"
    );
    let _ = writeln!(
        w,
        "g = {{ value = 9.81, unit = \"m/s^2\", description = \"gravity\" }}"
    );
    for k in 1..=n {
        let m = 1.0 / (1.0 + 0.1 * k as f64);
        let l = 0.5 + 0.05 * k as f64;
        let _ = writeln!(
            w,
            "m_{k} = {{ value = {m:.4}, unit = \"kg\", description = \"mass of rod {k}\" }}"
        );
        let _ = writeln!(
            w,
            "l_{k} = {{ value = {l:.4}, unit = \"m\", description = \"length of rod {k}\" }}"
        );
    }
    let _ = writeln!(w, "\n[coordinates]");
    let _ = writeln!(
        w,
        "x = {{ description = \"cart position\", unit = \"m\", range = [-1.0, 1.0] }}"
    );
    let what = match frames {
        Frames::Relative => "relative to the previous rod (rod 1: from the downward vertical)",
        Frames::Absolute | Frames::Ground => "from the downward vertical",
    };
    for k in 1..=n {
        let _ = writeln!(
            w,
            "th_{k} = {{ description = \"angle of rod {k} {what}\", unit = \"rad\", \
             range = [-1.0, 1.0], rate_range = [-2.0, 2.0], guess = {:.3} }}",
            0.1 / k as f64
        );
    }
    let _ = writeln!(
        w,
        "\n[[frame]]\nname = \"cart\"\norigin = [\"x\", \"0\", \"0\"]"
    );
    for k in 1..=n {
        let _ = writeln!(w, "\n[[frame]]\nname = \"link_{k}\"");
        match frames {
            Frames::Relative | Frames::Absolute => {
                if k == 1 {
                    let _ = writeln!(w, "parent = \"cart\"");
                    let _ = writeln!(w, "rotation = [[\"y\", \"th_1\"]]");
                } else {
                    let _ = writeln!(w, "parent = \"link_{}\"", k - 1);
                    let _ = writeln!(w, "origin = [\"0\", \"0\", \"l_{}\"]", k - 1);
                    if frames == Frames::Relative {
                        let _ = writeln!(w, "rotation = [[\"y\", \"th_{k}\"]]");
                    } else {
                        let _ = writeln!(w, "rotation = [[\"y\", \"th_{k} - th_{}\"]]", k - 1);
                    }
                }
            }
            Frames::Ground => {
                let mut ox = String::from("x");
                let mut oz = String::from("0");
                for j in 1..k {
                    let _ = write!(ox, " + l_{j}*sin(th_{j})");
                    if j == 1 {
                        oz = format!("l_{j}*cos(th_{j})");
                    } else {
                        let _ = write!(oz, " + l_{j}*cos(th_{j})");
                    }
                }
                let _ = writeln!(w, "origin = [\"{ox}\", \"0\", \"{oz}\"]");
                let _ = writeln!(w, "rotation = [[\"y\", \"th_{k}\"]]");
            }
        }
    }
    let _ = writeln!(
        w,
        "\n[[body]]\nname = \"cart_body\"\nframe = \"cart\"\nmass = \"M\""
    );
    for k in 1..=n {
        let _ = writeln!(
            w,
            "\n[[body]]\nname = \"rod_{k}\"\nframe = \"link_{k}\"\nmass = \"m_{k}\"\n\
             position = [\"0\", \"0\", \"l_{k}/2\"]\n\
             inertia = {{ xx = \"m_{k}*l_{k}^2/12\", yy = \"m_{k}*l_{k}^2/12\" }}"
        );
    }
    let _ = writeln!(w, "\n[gravity]\nacceleration = \"g\"");
    let _ = writeln!(
        w,
        "\n[[damper]]\nname = \"cart_damper\"\ncoefficient = \"b\"\ndeflection = \"x\""
    );
    s
}

/// The SymPy name of a tape operand (see [`write_sympy`]).
fn sympy_operand(o: Operand, params: &[String], names: &[Option<String>]) -> String {
    match o {
        Operand::Slot(k) => names[k as usize].clone().unwrap_or_default(),
        Operand::Const(v) => format!("{v:?}"),
        Operand::Param(k) => params[k as usize].clone(),
        Operand::Pre(k) => format!("c_{k}"),
        Operand::Coord(i) => format!("q_{i}"),
        Operand::Rate(i) => format!("qd_{i}"),
        Operand::Time => "t".to_string(),
    }
}

/// One instruction of a tape in SymPy's syntax, its operands in
/// parentheses (so that the text keeps the tape's structure when parsed
/// without evaluation).
fn sympy_instr(tape: &Tape, k: usize, params: &[String], names: &[Option<String>]) -> String {
    let ins = tape.instrs[k];
    let arg = |j: usize| -> String {
        match ins.args[j] {
            Operand::Slot(s) if names[s as usize].is_none() => {
                format!("({})", sympy_instr(tape, s as usize, params, names))
            }
            o => format!("({})", sympy_operand(o, params, names)),
        }
    };
    match ins.op {
        Op::Add => format!("{} + {}", arg(0), arg(1)),
        Op::Sub => format!("{} - {}", arg(0), arg(1)),
        Op::Mul => format!("{}*{}", arg(0), arg(1)),
        Op::Div => format!("{}/{}", arg(0), arg(1)),
        Op::Neg => format!("-{}", arg(0)),
        Op::Powi(n) => format!("{}**{n}", arg(0)),
        Op::Sqrt => format!("sqrt{}", arg(0)),
        Op::Powf => format!("{}**{}", arg(0), arg(1)),
        Op::Ln => format!("log{}", arg(0)),
        Op::Sign => format!("sign{}", arg(0)),
        Op::Min => format!("Min({}, {})", arg(0), arg(1)),
        Op::Max => format!("Max({}, {})", arg(0), arg(1)),
        Op::Atan2 => format!("atan2({}, {})", arg(0), arg(1)),
        Op::Select => format!(
            "Piecewise(({}, {} > 0), ({}, True))",
            arg(1),
            arg(0),
            arg(2)
        ),
        op => format!("{}{}", format!("{op:?}").to_lowercase(), arg(0)),
    }
}

/// Writes A + S of the first phase of the n-link chain for
/// `scripts/cse_vs_sympy.py` (see `--sympy-dir`).
fn write_sympy(dir: &Path, n: usize, frames: Frames) -> Result<()> {
    let text = chain_spec(n, frames);
    let label = format!("chain{n}.toml");
    let spec = codegen::spec::parse(&text, &label).map_err(|e| anyhow!("{e}"))?;
    let lw = codegen::lower::lower(&spec, &label).map_err(|e| anyhow!("{e}"))?;
    let (cas, gm) = (&lw.cas, &lw.model);
    let tapes = codegen::emit::tapes(cas, gm);
    let params: Vec<String> = gm.info.params.iter().map(|p| p.name.clone()).collect();
    // The expression DAG, children first, precomputed nodes as symbols.
    let roots = Function::MassMatrixRhs.roots(&gm.phases[0]);
    let pre: std::collections::HashMap<Id, usize> = (tapes.precomputed.iter())
        .enumerate()
        .map(|(k, &id)| (id, k))
        .collect();
    let mut order = Vec::new();
    let mut seen = std::collections::HashSet::new();
    let mut stack = roots.clone();
    while let Some(id) = stack.pop() {
        if !seen.insert(id) {
            continue;
        }
        order.push(id);
        if !pre.contains_key(&id) {
            stack.extend(cas.children(id));
        }
    }
    order.sort_unstable();
    let mut dag =
        String::from("# A + S of the first phase (generated by examples/scaling.rs --sympy-dir)\n");
    let mut symbols: Vec<String> = params.clone();
    symbols.extend((0..gm.dim()).flat_map(|i| [format!("q_{i}"), format!("qd_{i}")]));
    symbols.push("t".into());
    symbols.extend((0..tapes.precomputed.len()).map(|k| format!("c_{k}")));
    let _ = writeln!(
        dag,
        "{} = symbols({:?})",
        symbols.join(", ") + ",",
        symbols.join(" ")
    );
    let name = |id: Id| -> String {
        match pre.get(&id) {
            Some(k) => format!("c_{k}"),
            None => format!("n{}", id.0),
        }
    };
    for &id in &order {
        if pre.contains_key(&id) {
            continue;
        }
        let kids: Vec<String> = cas.children(id).into_iter().map(name).collect();
        let e = match cas.node(id) {
            Node::Const(b) => format!("Float({:?})", f64::from_bits(*b)),
            Node::Sym(s) => match cas.sym_kind(*s) {
                SymKind::Coord(i) => format!("q_{i}"),
                SymKind::Rate(i) => format!("qd_{i}"),
                SymKind::Time => "t".into(),
                _ => cas.sym_name(*s).to_string(),
            },
            Node::Add(_) => format!("Add({})", kids.join(", ")),
            Node::Mul(_) => format!("Mul({})", kids.join(", ")),
            Node::Pow(..) => format!("Pow({})", kids.join(", ")),
            Node::Func(f, _) => format!("{}({})", f.name(), kids[0]),
            Node::Atan2(..) => format!("atan2({})", kids.join(", ")),
            Node::Min(..) => format!("Min({})", kids.join(", ")),
            Node::Max(..) => format!("Max({})", kids.join(", ")),
            Node::IfPos(..) => format!(
                "Piecewise(({}, {} > 0), ({}, True))",
                kids[1], kids[0], kids[2]
            ),
            Node::Keep(_) => kids[0].clone(),
        };
        let _ = writeln!(dag, "n{} = {e}", id.0);
    }
    let r: Vec<String> = roots.iter().map(|&id| name(id)).collect();
    let _ = writeln!(dag, "roots = [{}]", r.join(", "));
    std::fs::write(dir.join(format!("chain{n}_dag.py")), dag)?;
    // Our tape, one assignment per statement.
    let tape = tapes.get(0, Function::MassMatrixRhs);
    let mut names: Vec<Option<String>> = vec![None; tape.instrs.len()];
    let mut listing = String::new();
    for (k, st) in tape.stmts.iter().enumerate() {
        let lhs = match st.bind {
            Bind::Let(id) => format!("x{id}"),
            Bind::Part(id, j) => format!("x{id}_{j}"),
            Bind::Store(j) => format!("out_{j}"),
        };
        let rhs = match st.value {
            Operand::Slot(v) if tape.stmt_range(k).contains(&(v as usize)) => {
                sympy_instr(tape, v as usize, &params, &names)
            }
            o => sympy_operand(o, &params, &names),
        };
        let _ = writeln!(listing, "{lhs} = {rhs}");
        if let (Bind::Let(_) | Bind::Part(..), Operand::Slot(v)) = (st.bind, st.value) {
            names[v as usize] = Some(lhs);
        }
    }
    std::fs::write(dir.join(format!("chain{n}_tape.txt")), listing)?;
    Ok(())
}

/// Median of a non-empty sample.
fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let k = v.len();
    if k % 2 == 1 {
        v[k / 2]
    } else {
        (v[k / 2 - 1] + v[k / 2]) / 2.0
    }
}

/// Runs `f` at least 3 and at most 15 times, until `budget` is spent;
/// returns the median wall time [s] and the last result.
fn timed<T>(budget: f64, mut f: impl FnMut() -> Result<T>) -> Result<(f64, T)> {
    let mut times = Vec::new();
    let start = Instant::now();
    loop {
        let t0 = Instant::now();
        let r = f()?;
        times.push(t0.elapsed().as_secs_f64());
        if times.len() >= 15 || (times.len() >= 3 && start.elapsed().as_secs_f64() > budget) {
            return Ok((median(times), r));
        }
    }
}

/// One row of the table.
#[derive(Debug, Clone, Default)]
struct Row {
    n: usize,
    derive_ms: f64,
    emit_ms: f64,
    ops_before: f64,
    ops_after: f64,
    code_bytes: usize,
    /// Largest function after CSE (name, ops).
    largest: (String, f64),
    /// Sum over all functions after CSE.
    ops_module: f64,
    /// Calls of elementary functions (sin, cos, ...) of A + S after CSE,
    /// part of `ops_after`.
    calls_after: f64,
    /// The fastest batch of the A + S timing (ns per call); `eval_ns` is
    /// the median batch.
    eval_min_ns: Option<f64>,
    compile_lib_s: Option<f64>,
    compile_bin_s: Option<f64>,
    eval_ns: Option<f64>,
}

impl Row {
    fn compile_s(&self) -> Option<f64> {
        Some(self.compile_lib_s? + self.compile_bin_s?)
    }
}

/// Derivation, emission and counts for one n.
fn codegen_row(
    n: usize,
    frames: Frames,
    chains: ChainsArg,
    budget: f64,
    piece_ops: usize,
) -> Result<(Row, String)> {
    let text = chain_spec(n, frames);
    let label = format!("chain{n}.toml");
    let (derive_s, lowered) = timed(budget, || {
        let spec = codegen::spec::parse(&text, &label).map_err(|e| anyhow!("{e}"))?;
        codegen::lower::lower_with_chains(&spec, &label, None, chains.into())
            .map_err(|e| anyhow!("{e}"))
    })?;
    let (emit_s, (code, stats)) = timed(budget, || {
        let opts = codegen::emit::EmitOptions { piece_ops };
        Ok(codegen::emit::emit_model_with(
            &lowered.cas,
            &lowered.model,
            &opts,
        ))
    })?;
    let f = stats
        .functions
        .iter()
        .find(|f| f.function == Some(codegen::emit::Function::MassMatrixRhs))
        .ok_or_else(|| anyhow!("no mass_matrix_rhs in the stats"))?;
    let largest = stats
        .functions
        .iter()
        .max_by(|a, b| a.after.total().total_cmp(&b.after.total()))
        .map(|f| (f.name().to_string(), f.after.total()))
        .unwrap_or_default();
    let row = Row {
        n,
        derive_ms: derive_s * 1e3,
        emit_ms: emit_s * 1e3,
        ops_before: f.before.total(),
        ops_after: f.after.total(),
        code_bytes: code.len(),
        largest,
        ops_module: stats.functions.iter().map(|f| f.after.total()).sum(),
        calls_after: f.after.calls,
        ..Row::default()
    };
    Ok((row, code))
}

const LIB_RS: &str = r#"//! A generated chain model (examples/scaling.rs).
#[allow(
    clippy::all,
    clippy::pedantic,
    non_snake_case,
    unused_variables,
    unused_parens,
    missing_docs,
    dead_code
)]
pub mod model {
    include!("model.rs");
}
"#;

const MAIN_RS: &str = r#"//! Times `mass_matrix_rhs` of the generated model; prints ns per call.
use std::hint::black_box;
use std::time::Instant;

const N: usize = chain::model::N;

fn batch(m: &mut launcher_core::Model, q: &[f64; N], qd: &[f64; N], iters: u64) -> f64 {
    let mut a = [0.0; N * N];
    let mut s = [0.0; N];
    let t0 = Instant::now();
    for _ in 0..iters {
        m.mass_matrix_rhs(black_box(0.0), black_box(q), black_box(qd), &mut a, &mut s);
        black_box((&a, &s));
    }
    t0.elapsed().as_secs_f64()
}

fn main() {
    let mut m = chain::model::model();
    let mut q = [0.0; N];
    let mut qd = [0.0; N];
    for i in 0..N {
        q[i] = 0.3 - 0.02 * i as f64;
        qd[i] = 0.5 - 0.04 * i as f64;
    }
    let mut iters = 1u64;
    while batch(&mut m, &q, &qd, iters) < 0.002 {
        iters *= 2;
    }
    // 201 batches of at least 2 ms: the median, and the minimum (the
    // batches no other process interrupted, on a shared machine).
    let mut t: Vec<f64> = (0..201).map(|_| batch(&mut m, &q, &qd, iters) / iters as f64).collect();
    t.sort_by(f64::total_cmp);
    println!("{} {}", t[t.len() / 2] * 1e9, t[0] * 1e9);
}
"#;

/// Name of the timing binary of every generated package.
const BIN: &str = "chain_eval";

/// The cargo packages of the study and how to build them. Every package has
/// its own name (`scaling_<dir>`): cargo hashes path packages relative to
/// their workspace root, so same-named packages would share one fingerprint
/// and artifact name in the shared target directory.
struct Workshop {
    root: PathBuf,
    target: PathBuf,
    lock: Option<String>,
    core: PathBuf,
    /// rustc's `-C target-cpu` for every build.
    cpu: String,
}

impl Workshop {
    fn new(root: &Path, cpu: &str) -> Result<Self> {
        if cpu.is_empty()
            || !cpu
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
        {
            bail!("--target-cpu {cpu:?}: expected a CPU name of rustc's (`native`, `x86-64`, `znver4`, ...)");
        }
        let repo = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
        std::fs::create_dir_all(root).with_context(|| format!("creating {}", root.display()))?;
        let root = root.canonicalize()?;
        Ok(Self {
            // One target directory per CPU: the flags differ, so sharing
            // one would rebuild the dependencies at every switch.
            target: root.join(format!("target-{cpu}")),
            root,
            lock: std::fs::read_to_string(repo.join("Cargo.lock")).ok(),
            core: repo.join("launcher-core"),
            cpu: cpu.to_string(),
        })
    }

    /// Writes the package for `name` with the generated module `code`.
    fn package(&self, name: &str, code: &str) -> Result<PathBuf> {
        let dir = self.root.join(name);
        std::fs::create_dir_all(dir.join("src"))?;
        let manifest = format!(
            "[package]\nname = \"scaling_{name}\"\nversion = \"0.1.0\"\nedition = \"2021\"\n\
             publish = false\n\n\
             # Not part of the repository's workspace.\n[workspace]\n\n\
             [lib]\nname = \"chain\"\npath = \"src/lib.rs\"\n\n\
             [[bin]]\nname = \"{BIN}\"\npath = \"src/main.rs\"\n\n\
             [dependencies]\nlauncher-core = {{ path = {:?} }}\n",
            self.core.display().to_string()
        );
        write_if_changed(&dir.join("Cargo.toml"), &manifest)?;
        if let Some(lock) = &self.lock {
            if !dir.join("Cargo.lock").exists() {
                std::fs::write(dir.join("Cargo.lock"), lock)?;
            }
        }
        write_if_changed(&dir.join("src/lib.rs"), LIB_RS)?;
        write_if_changed(&dir.join("src/main.rs"), MAIN_RS)?;
        std::fs::write(dir.join("src/model.rs"), code)?;
        Ok(dir)
    }

    /// `cargo build --release <extra>` in `dir`; the wall time, or `None`
    /// after `timeout` (the build's process group is then killed).
    fn build(&self, dir: &Path, extra: &[&str], timeout: f64) -> Result<Option<f64>> {
        use std::os::unix::process::CommandExt as _;
        let mut cmd = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
        for (k, _) in std::env::vars() {
            if k.starts_with("CARGO_") && k != "CARGO_HOME" {
                cmd.env_remove(k);
            }
        }
        cmd.current_dir(dir)
            .env("CARGO_TARGET_DIR", &self.target)
            .env_remove("RUSTFLAGS")
            .env(
                "CARGO_ENCODED_RUSTFLAGS",
                format!("-Ctarget-cpu={}", self.cpu),
            )
            .args(["build", "--release", "--offline", "--quiet"])
            .args(extra)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .process_group(0);
        let t0 = Instant::now();
        let mut child = cmd.spawn().context("starting cargo")?;
        let mut stderr = child.stderr.take();
        let reader = std::thread::spawn(move || {
            let mut s = String::new();
            if let Some(e) = stderr.as_mut() {
                let _ = std::io::Read::read_to_string(e, &mut s);
            }
            s
        });
        loop {
            if let Some(status) = child.try_wait()? {
                let wall = t0.elapsed().as_secs_f64();
                let err = reader.join().unwrap_or_default();
                if !status.success() {
                    bail!("cargo build in {} failed:\n{err}", dir.display());
                }
                return Ok(Some(wall));
            }
            if t0.elapsed().as_secs_f64() > timeout {
                let pgid = child.id();
                let _ = Command::new("kill")
                    .args(["-TERM", "--", &format!("-{pgid}")])
                    .status();
                let _ = child.wait();
                return Ok(None);
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// Runs the timing binary of the package in `dir`.
    /// The median and the minimum ns per call of the timing binary.
    fn eval(&self, dir: &Path) -> Result<(f64, f64)> {
        let _ = dir;
        let exe = self.target.join("release").join(BIN);
        let out = Command::new(&exe)
            .output()
            .with_context(|| format!("running {}", exe.display()))?;
        if !out.status.success() {
            bail!(
                "{} failed: {}",
                exe.display(),
                String::from_utf8_lossy(&out.stderr)
            );
        }
        let s = String::from_utf8_lossy(&out.stdout);
        let v: Vec<f64> = (s.split_whitespace())
            .map(str::parse)
            .collect::<Result<_, _>>()
            .with_context(|| format!("parsing the timing `{}`", s.trim()))?;
        match v[..] {
            [median, min] => Ok((median, min)),
            _ => bail!("parsing the timing `{}`: two numbers expected", s.trim()),
        }
    }
}

fn write_if_changed(path: &Path, content: &str) -> Result<()> {
    if std::fs::read_to_string(path).is_ok_and(|old| old == content) {
        return Ok(());
    }
    std::fs::write(path, content).with_context(|| format!("writing {}", path.display()))
}

/// Least-squares line `y = slope x + intercept` with its R^2.
fn line_fit(pts: &[(f64, f64)]) -> Option<Fit> {
    if pts.len() < 2 {
        return None;
    }
    let k = pts.len() as f64;
    let (sx, sy) = pts.iter().fold((0.0, 0.0), |(a, b), p| (a + p.0, b + p.1));
    let (mx, my) = (sx / k, sy / k);
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let syy: f64 = pts.iter().map(|p| (p.1 - my).powi(2)).sum();
    let slope = sxy / sxx;
    let r2 = if syy > 0.0 {
        sxy * sxy / (sxx * syy)
    } else {
        1.0
    };
    Some(Fit {
        slope,
        intercept: my - slope * mx,
        r2,
    })
}

/// A least-squares line and its coefficient of determination.
#[derive(Debug, Clone, Copy)]
struct Fit {
    slope: f64,
    intercept: f64,
    r2: f64,
}

/// A quantity of a row, if it was measured.
type Quantity = dyn Fn(&Row) -> Option<f64>;

/// The fits of one quantity against n.
#[derive(Debug, Clone)]
struct Fits {
    name: String,
    power: Option<Fit>,
    exp: Option<Fit>,
}

/// Power law `y = c n^k`: the fit of `ln y` against `ln n`.
fn power_fit(points: &[(f64, f64)]) -> Option<Fit> {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|p| p.0 > 0.0 && p.1 > 0.0)
        .map(|p| (p.0.ln(), p.1.ln()))
        .collect();
    line_fit(&pts)
}

/// Exponential `y = c r^n`: the fit of `ln y` against `n`.
fn exp_fit(points: &[(f64, f64)]) -> Option<Fit> {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|p| p.1 > 0.0)
        .map(|p| (p.0, p.1.ln()))
        .collect();
    line_fit(&pts)
}

fn opt(v: Option<f64>, prec: usize) -> String {
    v.map_or_else(|| "-".to_string(), |x| format!("{x:.prec$}"))
}

fn print_header() {
    println!(
        "{:>3} {:>10} {:>9} {:>12} {:>10} {:>6} {:>11} {:>10} {:>10} {:>11} {:>9}  largest function (ops after CSE)",
        "n", "derive ms", "emit ms", "ops no CSE", "ops CSE", "calls", "code bytes", "compile s", "(lib+bin)", "eval ns", "min ns"
    );
}

fn print_row(r: &Row) {
    let split = match (r.compile_lib_s, r.compile_bin_s) {
        (Some(a), Some(b)) => format!("{a:.1}+{b:.1}"),
        _ => "-".into(),
    };
    println!(
        "{:>3} {:>10.2} {:>9.2} {:>12} {:>10} {:>6} {:>11} {:>10} {:>10} {:>11} {:>9}  {} {}",
        r.n,
        r.derive_ms,
        r.emit_ms,
        r.ops_before,
        r.ops_after,
        r.calls_after,
        r.code_bytes,
        opt(r.compile_s(), 1),
        split,
        opt(r.eval_ns, 1),
        opt(r.eval_min_ns, 1),
        r.largest.0,
        r.largest.1
    );
}

fn write_csv(path: &Path, rows: &[Row]) -> Result<()> {
    let mut s = String::from(
        "n,derive_ms,emit_ms,ops_before_cse,ops_after_cse,code_bytes,compile_s,compile_lib_s,compile_bin_s,eval_ns,largest_function,largest_function_ops_after_cse,module_ops_after_cse,calls_after_cse,eval_min_ns\n",
    );
    let o = |v: Option<f64>| v.map_or(String::new(), |x| format!("{x:.4}"));
    for r in rows {
        let _ = writeln!(
            s,
            "{},{:.4},{:.4},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.n,
            r.derive_ms,
            r.emit_ms,
            r.ops_before,
            r.ops_after,
            r.code_bytes,
            o(r.compile_s()),
            o(r.compile_lib_s),
            o(r.compile_bin_s),
            o(r.eval_ns),
            r.largest.0,
            r.largest.1,
            r.ops_module,
            r.calls_after,
            o(r.eval_min_ns)
        );
    }
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d)?;
    }
    std::fs::write(path, s).with_context(|| format!("writing {}", path.display()))
}

/// Two log-log panels: operation counts and code size; times.
fn plot(path: &Path, rows: &[Row], fits: &[Fits], frames: Frames) -> Result<()> {
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d)?;
    }
    let err = |e: &dyn std::fmt::Display| anyhow!("cannot draw `{}`: {e}", path.display());
    let root = SVGBackend::new(path, (1280, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let (left, right) = root.split_horizontally(640);
    let n_max = rows.iter().map(|r| r.n).max().unwrap_or(2).max(2) as f64;
    let x_range = (0.9f64..n_max * 1.1).log_scale();
    let fit_of = |name: &str| {
        fits.iter()
            .find(|f| f.name == name)
            .map_or(String::new(), |f| match (f.power, f.exp) {
                (Some(p), Some(e)) if e.r2 > p.r2 => {
                    format!(" (~{:.2}^n)", e.slope.exp())
                }
                (Some(p), _) => format!(" (~n^{:.2})", p.slope),
                _ => String::new(),
            })
    };
    type Series = (String, RGBColor, Vec<(f64, f64)>);

    let draw_panel = |area: &DrawingArea<SVGBackend, plotters::coord::Shift>,
                      title: &str,
                      y_desc: &str,
                      series: Vec<Series>|
     -> Result<()> {
        let all: Vec<f64> = series
            .iter()
            .flat_map(|s| s.2.iter().map(|p| p.1))
            .filter(|v| *v > 0.0)
            .collect();
        let lo = all.iter().copied().fold(f64::INFINITY, f64::min).max(1e-12);
        let hi = all
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max)
            .max(lo * 10.0);
        let mut chart = ChartBuilder::on(area)
            .caption(title, ("sans-serif", 22).into_font())
            .margin(16)
            .x_label_area_size(48)
            .y_label_area_size(80)
            .build_cartesian_2d(x_range.clone(), (lo / 2.0..hi * 2.0).log_scale())
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc("n (links)")
            .y_desc(y_desc)
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .axis_desc_style(("sans-serif", 18))
            .label_style(("sans-serif", 14))
            .max_light_lines(1)
            .light_line_style(RGBColor(240, 240, 240))
            .bold_line_style(RGBColor(215, 215, 215))
            .draw()
            .map_err(|e| err(&e))?;
        for (name, color, pts) in series {
            let pts: Vec<(f64, f64)> = pts.into_iter().filter(|p| p.1 > 0.0).collect();
            chart
                .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
                .map_err(|e| err(&e))?
                .label(name)
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 20, y)], color.stroke_width(2))
                });
            chart
                .draw_series(pts.into_iter().map(|p| Circle::new(p, 3, color.filled())))
                .map_err(|e| err(&e))?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.3))
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(|e| err(&e))?;
        Ok(())
    };
    let pts = |f: &dyn Fn(&Row) -> Option<f64>| -> Vec<(f64, f64)> {
        rows.iter()
            .filter_map(|r| f(r).map(|v| (r.n as f64, v)))
            .collect()
    };
    draw_panel(
        &left,
        &format!("A+S operation counts, code size ({frames:?} frames)"),
        "count",
        vec![
            (
                format!("ops before CSE{}", fit_of("ops_before_cse")),
                RGBColor(200, 60, 40),
                pts(&|r| Some(r.ops_before)),
            ),
            (
                format!("ops after CSE{}", fit_of("ops_after_cse")),
                RGBColor(30, 90, 200),
                pts(&|r| Some(r.ops_after)),
            ),
            (
                format!("code bytes / 10{}", fit_of("code_bytes")),
                RGBColor(90, 150, 60),
                pts(&|r| Some(r.code_bytes as f64 / 10.0)),
            ),
        ],
    )?;
    draw_panel(
        &right,
        "Times",
        "milliseconds",
        vec![
            (
                format!("derive (parse + lower){}", fit_of("derive_ms")),
                RGBColor(200, 60, 40),
                pts(&|r| Some(r.derive_ms)),
            ),
            (
                format!("emit{}", fit_of("emit_ms")),
                RGBColor(230, 150, 30),
                pts(&|r| Some(r.emit_ms)),
            ),
            (
                format!("cargo build --release{}", fit_of("compile_s")),
                RGBColor(120, 60, 160),
                pts(&|r| r.compile_s().map(|s| s * 1e3)),
            ),
            (
                format!("one A+S evaluation{}", fit_of("eval_ns")),
                RGBColor(30, 90, 200),
                pts(&|r| r.eval_ns.map(|ns| ns * 1e-6)),
            ),
        ],
    )?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

/// Measures every n of the range (see the module docs).
fn measure(args: &Args) -> Result<Vec<Row>> {
    let compile_max = if args.no_compile {
        0
    } else {
        args.compile_max_n.unwrap_or(args.max_n)
    };
    let shop = Workshop::new(&args.work_dir, &args.target_cpu)?;
    if compile_max >= args.min_n {
        // The dependencies once, with a one-link package, so that the timed
        // builds compile the generated crate only.
        let (_, code) = codegen_row(1, args.frames, args.chains, 0.0, args.piece_ops)?;
        let dir = shop.package("deps", &code)?;
        eprintln!("building the dependencies once in {} ...", dir.display());
        shop.build(&dir, &[], 3600.0)?;
    }
    print_header();
    let mut rows = Vec::new();
    let mut compile_gave_up: Option<usize> = None;
    for n in args.min_n..=args.max_n {
        let (mut row, code) =
            codegen_row(n, args.frames, args.chains, args.rep_budget, args.piece_ops)?;
        if n <= compile_max && compile_gave_up.is_none() {
            let dir = shop.package(&format!("chain{n}"), &code)?;
            // Up to date whatever others change meanwhile (not timed).
            shop.build(&dir, &["-p", "launcher-core"], 3600.0)?;
            match shop.build(&dir, &["--lib"], args.compile_timeout)? {
                Some(lib) => {
                    row.compile_lib_s = Some(lib);
                    row.compile_bin_s = shop.build(&dir, &["--bin", BIN], args.compile_timeout)?;
                    if row.compile_bin_s.is_some() {
                        let (median, min) = shop.eval(&dir)?;
                        row.eval_ns = Some(median);
                        row.eval_min_ns = Some(min);
                    } else {
                        compile_gave_up = Some(n);
                    }
                }
                None => compile_gave_up = Some(n),
            }
        }
        print_row(&row);
        rows.push(row);
    }
    if let Some(n) = compile_gave_up {
        println!(
            "compile timed out ({} s) at n = {n}; no compiles above it",
            args.compile_timeout
        );
    }
    Ok(rows)
}

/// Reads a table written by [`write_csv`] (columns found by their header;
/// an empty cell is a quantity that was not measured).
fn read_csv(path: &Path) -> Result<Vec<Row>> {
    let mut reader =
        csv::Reader::from_path(path).with_context(|| format!("reading {}", path.display()))?;
    let header = reader.headers()?.clone();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| anyhow!("{}: no column `{name}`", path.display()))
    };
    let c = [
        col("n")?,
        col("derive_ms")?,
        col("emit_ms")?,
        col("ops_before_cse")?,
        col("ops_after_cse")?,
        col("code_bytes")?,
        col("compile_lib_s")?,
        col("compile_bin_s")?,
        col("eval_ns")?,
        col("largest_function")?,
        col("largest_function_ops_after_cse")?,
        col("module_ops_after_cse")?,
    ];
    // Written since the op-count floor: absent from older tables.
    let calls = col("calls_after_cse").ok();
    let eval_min = col("eval_min_ns").ok();
    let mut rows = Vec::new();
    for record in reader.records() {
        let record = record.with_context(|| format!("reading {}", path.display()))?;
        let line = record.position().map_or(0, |p| p.line());
        let get = |i: usize| record.get(i).unwrap_or("");
        let num = |i: usize| -> Result<f64> {
            get(i)
                .parse()
                .with_context(|| format!("{}:{line}: `{}`", path.display(), get(i)))
        };
        let opt = |i: usize| -> Option<f64> { get(i).parse().ok() };
        rows.push(Row {
            n: num(c[0])? as usize,
            derive_ms: num(c[1])?,
            emit_ms: num(c[2])?,
            ops_before: num(c[3])?,
            ops_after: num(c[4])?,
            code_bytes: num(c[5])? as usize,
            compile_lib_s: opt(c[6]),
            compile_bin_s: opt(c[7]),
            eval_ns: opt(c[8]),
            largest: (get(c[9]).to_string(), num(c[10])?),
            ops_module: num(c[11])?,
            calls_after: calls.map_or(Ok(0.0), num)?,
            eval_min_ns: eval_min.and_then(opt),
        });
    }
    Ok(rows)
}

fn main() -> Result<()> {
    let args = Args::parse();
    if args.throughput {
        let (per_ns, sin, cos) = throughput();
        println!(
            "scalar additions and multiplications: {per_ns:.2} per ns; sin {sin:.2} ns, cos {cos:.2} ns per call"
        );
        return Ok(());
    }
    if let Some(n) = args.print_spec {
        print!("{}", chain_spec(n, args.frames));
        return Ok(());
    }
    if args.min_n == 0 || args.max_n < args.min_n {
        bail!("need 1 <= --min-n <= --max-n");
    }
    if let Some(dir) = &args.sympy_dir {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        for n in args.min_n..=args.max_n {
            write_sympy(dir, n, args.frames)?;
        }
        return Ok(());
    }
    let started = Instant::now();
    let rows = match &args.from_csv {
        Some(path) => {
            let rows = read_csv(path)?;
            print_header();
            rows.iter().for_each(print_row);
            rows
        }
        None => measure(&args)?,
    };
    let series: [(&str, &Quantity); 7] = [
        ("ops_before_cse", &|r| Some(r.ops_before)),
        ("ops_after_cse", &|r| Some(r.ops_after)),
        ("code_bytes", &|r| Some(r.code_bytes as f64)),
        ("derive_ms", &|r| Some(r.derive_ms)),
        ("emit_ms", &|r| Some(r.emit_ms)),
        ("compile_s", &|r| r.compile_s()),
        ("eval_ns", &|r| r.eval_ns),
    ];
    let fits: Vec<Fits> = series
        .iter()
        .map(|(name, f)| {
            let pts: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| r.n >= 4)
                .filter_map(|r| f(r).map(|v| (r.n as f64, v)))
                .collect();
            Fits {
                name: name.to_string(),
                power: power_fit(&pts),
                exp: exp_fit(&pts),
            }
        })
        .collect();
    println!(
        "\nleast-squares fits for n >= 4: power law y = c n^k (ln y on ln n) and \
         exponential y = c r^n (ln y on n), with R^2 of each:"
    );
    for f in &fits {
        match (f.power, f.exp) {
            (Some(p), Some(e)) => println!(
                "  {:<15} k = {:.3} (c = {:.4e}, R^2 = {:.5})   r = {:.3} per link (R^2 = {:.5})",
                f.name,
                p.slope,
                p.intercept.exp(),
                p.r2,
                e.slope.exp(),
                e.r2
            ),
            _ => println!("  {:<15} (fewer than two points with n >= 4)", f.name),
        }
    }
    write_csv(&args.csv, &rows)?;
    plot(&args.svg, &rows, &fits, args.frames)?;
    println!(
        "\nwrote {} and {}; total {:.1} s",
        args.csv.display(),
        args.svg.display(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

//! The interpreter: a tape compiled for evaluation.
//!
//! Every value lives in one register file: the parameters, the
//! precomputed values, the time, the coordinates and rates, the constants,
//! then one register per result. Two things make the interpreter fast
//! without changing a bit of what it computes:
//!
//! - **Chains are folded.** A sum or product of several terms is a chain
//!   of binary instructions in the tape, each intermediate read once, by
//!   the next. The program computes such a chain as one fold: `acc = a;
//!   acc = acc * b; acc = acc * c; ...` in the tape's order, keeping the
//!   intermediates in a register of the CPU instead of the file. A
//!   subtraction in a chain of sums is the addition of the operand
//!   multiplied by `-1`: negation is exact, and IEEE 754 defines `x - y` as
//!   `x + (-y)`, so the result is the same bits.
//! - **One dispatch per run.** The folds and the remaining instructions
//!   are reordered into runs of one kind each (an operation, or a fold of a
//!   given length), a unit joining the run of its kind as soon as its
//!   operands are computed; each run is a tight loop over operand indices
//!   (with a register file of at most 65,536 entries, 16-bit indices into a
//!   fixed-size array: no bounds checks). Reordering units whose operands
//!   are computed changes no value: every operation still applies to the
//!   same operands.
//!
//! So the results are those of [`Tape::eval`] and of the generated code,
//! bit for bit. Evaluation allocates nothing once the register file exists
//! ([`Program::registers`]).

use std::collections::HashMap;

use super::op::{powi, sign};
use super::{Inputs, Op, Operand, Tape};

/// The sizes of a tape's inputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Dims {
    /// Parameters.
    pub params: usize,
    /// Precomputed values.
    pub pre: usize,
    /// Coordinates (and rates).
    pub coords: usize,
}

/// The longest fold: a longer chain is several folds in a row.
const MAX_FOLD: usize = 8;

/// The register files of at most this many entries run without bounds
/// checks.
const SMALL: usize = 1 << 16;

/// What a unit of the program computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Kind {
    /// One operation (not a sum or product step).
    Op(Op),
    /// A product of `k + 1` operands, left to right.
    Mul(u8),
    /// A sum of `k + 1` operands with signs, left to right.
    Sum(u8),
}

impl Kind {
    /// Operand indices per unit.
    fn width(self) -> usize {
        match self {
            Kind::Op(op) => op.arity(),
            Kind::Mul(k) | Kind::Sum(k) => k as usize + 1,
        }
    }
}

/// A run of `count` units of one kind: their operands from `at` in the
/// index array (`width` each), their signs from `sgn` (sums), their
/// results in the registers from `dst` on.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Run {
    kind: Kind,
    count: u32,
    at: u32,
    sgn: u32,
    dst: u32,
}

/// A tape compiled for evaluation: chains of sums and products folded,
/// the rest in runs of one kind, bit for bit what the tape computes (see
/// `tape/program.rs` for how).
#[derive(Debug, Clone, PartialEq)]
pub struct Program {
    dims: Dims,
    /// Register of the first constant, and the constants.
    consts_at: u32,
    consts: Vec<f64>,
    /// Registers in use.
    used: u32,
    runs: Vec<Run>,
    /// Operand registers, run after run.
    idx: Vec<u32>,
    /// The same, as 16-bit indices (when the file is small).
    idx16: Vec<u16>,
    /// `1.0` or `-1.0` per step of the sums.
    signs: Vec<f64>,
    /// Register of each output.
    outputs: Vec<u32>,
}

/// One unit before scheduling: a kind, its operands (tape operands, from
/// `at` in [`Units::args`], [`Kind::width`] of them), the signs of a sum's
/// steps (from `sgn` in [`Units::signs`], one fewer than the operands),
/// and the tape slot it computes.
struct Unit {
    kind: Kind,
    at: u32,
    sgn: u32,
    slot: u32,
}

/// The units of a tape, their operands and signs in two flat arrays (a
/// tape of the launcher has thousands of units: one allocation each would
/// cost more than the rest of the compilation).
struct Units {
    units: Vec<Unit>,
    args: Vec<Operand>,
    signs: Vec<f64>,
}

impl Units {
    /// The operands of `u`.
    fn args(&self, u: &Unit) -> &[Operand] {
        let at = u.at as usize;
        &self.args[at..at + u.kind.width()]
    }

    /// The signs of the steps of `u` (empty unless a sum).
    fn signs(&self, u: &Unit) -> &[f64] {
        match u.kind {
            Kind::Sum(k) => &self.signs[u.sgn as usize..u.sgn as usize + k as usize],
            _ => &[],
        }
    }
}

/// The units of a tape: chains of sums and of products folded (a step's
/// left operand is the previous step's result, read by nobody else), the
/// other instructions one each.
fn units(tape: &Tape) -> Units {
    let n = tape.instrs.len();
    let mut uses = vec![0u32; n];
    let slot = |o: &Operand| match *o {
        Operand::Slot(k) => Some(k as usize),
        _ => None,
    };
    for ins in &tape.instrs {
        for k in ins.operands().iter().filter_map(slot) {
            uses[k] += 1;
        }
    }
    for (_, v) in tape.stores() {
        if let Some(k) = slot(&v) {
            uses[k] += 1;
        }
    }
    let family = |op: Op| match op {
        Op::Mul => Some(false),
        Op::Add | Op::Sub => Some(true),
        _ => None,
    };
    // Whether instruction k continues the chain of its left operand.
    let continues = |k: usize| -> Option<usize> {
        let ins = &tape.instrs[k];
        let f = family(ins.op)?;
        let p = slot(&ins.args[0])?;
        (family(tape.instrs[p].op) == Some(f) && uses[p] == 1).then_some(p)
    };
    let mut absorbed = vec![false; n];
    for k in 0..n {
        if let Some(p) = continues(k) {
            absorbed[p] = true;
        }
    }
    let mut out = Units {
        units: Vec::with_capacity(n),
        args: Vec::with_capacity(2 * n),
        signs: Vec::new(),
    };
    let mut chain = Vec::new();
    for k in 0..n {
        if absorbed[k] {
            continue;
        }
        let ins = &tape.instrs[k];
        let Some(sum) = family(ins.op) else {
            out.units.push(Unit {
                kind: Kind::Op(ins.op),
                at: out.args.len() as u32,
                sgn: 0,
                slot: k as u32,
            });
            out.args.extend_from_slice(ins.operands());
            continue;
        };
        // The chain ending here, first step first.
        chain.clear();
        chain.push(k);
        while let Some(p) = continues(*chain.last().unwrap_or(&k)) {
            chain.push(p);
        }
        chain.reverse();
        let first = tape.instrs[chain[0]].args[0];
        // Folds of at most MAX_FOLD steps, each continuing the one before
        // (its first operand that fold's result).
        let mut acc = first;
        let folds = chain.len().div_ceil(MAX_FOLD);
        for (j, part) in chain.chunks(MAX_FOLD).enumerate() {
            let last = j == folds - 1;
            // A fold before the last writes the slot of its last step.
            let end = part[part.len() - 1] as u32;
            let at = out.args.len() as u32;
            let sgn = out.signs.len() as u32;
            out.args.push(acc);
            for &s in part {
                let i = &tape.instrs[s];
                out.args.push(i.args[1]);
                if sum {
                    out.signs.push(if i.op == Op::Sub { -1.0 } else { 1.0 });
                }
            }
            out.units.push(Unit {
                kind: if sum {
                    Kind::Sum(part.len() as u8)
                } else {
                    Kind::Mul(part.len() as u8)
                },
                at,
                sgn,
                slot: if last { k as u32 } else { end },
            });
            acc = Operand::Slot(end);
        }
    }
    out
}

/// The order in which the program performs the units: runs of one kind,
/// each as long as the dependencies allow. Repeatedly, the kind with the
/// most units ready is taken, and its run goes on while units of that kind
/// become ready.
fn schedule(units: &Units, slots: usize) -> Vec<usize> {
    let n = units.units.len();
    let mut producer = vec![u32::MAX; slots];
    for (u, unit) in units.units.iter().enumerate() {
        producer[unit.slot as usize] = u as u32;
    }
    // The users of each unit, in the order of the units reading them
    // (compressed rows: `users[first[p]..first[p + 1]]`).
    let mut pending = vec![0u32; n];
    let mut first = vec![0u32; n + 1];
    let producers = |unit: &Unit| {
        (units.args(unit).iter()).filter_map(|o| match *o {
            Operand::Slot(j) => Some(producer[j as usize]).filter(|&p| p != u32::MAX),
            _ => None,
        })
    };
    for (u, unit) in units.units.iter().enumerate() {
        for p in producers(unit) {
            pending[u] += 1;
            first[p as usize + 1] += 1;
        }
    }
    for p in 0..n {
        first[p + 1] += first[p];
    }
    let mut fill = first.clone();
    let mut users = vec![0u32; first[n] as usize];
    for (u, unit) in units.units.iter().enumerate() {
        for p in producers(unit) {
            users[fill[p as usize] as usize] = u as u32;
            fill[p as usize] += 1;
        }
    }
    let mut kinds: Vec<Kind> = Vec::new();
    let mut ready: Vec<std::collections::VecDeque<u32>> = Vec::new();
    let kind_of =
        |k: Kind, kinds: &mut Vec<Kind>, ready: &mut Vec<std::collections::VecDeque<u32>>| {
            match kinds.iter().position(|&x| x == k) {
                Some(i) => i,
                None => {
                    kinds.push(k);
                    ready.push(Default::default());
                    kinds.len() - 1
                }
            }
        };
    for (u, unit) in units.units.iter().enumerate() {
        if pending[u] == 0 {
            let i = kind_of(unit.kind, &mut kinds, &mut ready);
            ready[i].push_back(u as u32);
        }
    }
    let mut order = Vec::with_capacity(n);
    while order.len() < n {
        let Some(i) = (0..kinds.len())
            .filter(|&i| !ready[i].is_empty())
            .max_by_key(|&i| (ready[i].len(), std::cmp::Reverse(i)))
        else {
            break;
        };
        while let Some(u) = ready[i].pop_front() {
            order.push(u as usize);
            let (a, b) = (first[u as usize] as usize, first[u as usize + 1] as usize);
            for &v in &users[a..b] {
                pending[v as usize] -= 1;
                if pending[v as usize] == 0 {
                    let j = kind_of(units.units[v as usize].kind, &mut kinds, &mut ready);
                    ready[j].push_back(v);
                }
            }
        }
    }
    order
}

/// A register file the loops index: a fixed-size array with 16-bit
/// indices (in bounds by their type), or any slice.
trait File {
    type Ix: Copy;
    fn get(&self, i: Self::Ix) -> f64;
    fn set(&mut self, i: usize, v: f64);
}

impl File for [f64; SMALL] {
    type Ix = u16;
    #[inline(always)]
    fn get(&self, i: u16) -> f64 {
        self[usize::from(i)]
    }
    #[inline(always)]
    fn set(&mut self, i: usize, v: f64) {
        self[i & (SMALL - 1)] = v;
    }
}

impl File for [f64] {
    type Ix = u32;
    #[inline(always)]
    fn get(&self, i: u32) -> f64 {
        self[i as usize]
    }
    #[inline(always)]
    fn set(&mut self, i: usize, v: f64) {
        self[i] = v;
    }
}

/// Runs `runs` on `regs` with the operand indices `idx` (of the file's
/// index type).
fn execute<F: File + ?Sized>(regs: &mut F, runs: &[Run], idx: &[F::Ix], signs: &[f64]) {
    for run in runs {
        let (at, count, dst) = (run.at as usize, run.count as usize, run.dst as usize);
        let w = run.kind.width();
        let args = &idx[at..at + count * w];
        macro_rules! unary {
            ($f:expr) => {
                for (j, &x) in args.iter().enumerate() {
                    regs.set(dst + j, $f(regs.get(x)));
                }
            };
        }
        macro_rules! binary {
            ($f:expr) => {
                for (j, xy) in args.chunks_exact(2).enumerate() {
                    if let Ok(&[x, y]) = <&[F::Ix; 2]>::try_from(xy) {
                        regs.set(dst + j, $f(regs.get(x), regs.get(y)));
                    }
                }
            };
        }
        macro_rules! products {
            ($w:literal) => {{
                for (j, xs) in args.chunks_exact($w).enumerate() {
                    if let Ok(xs) = <&[F::Ix; $w]>::try_from(xs) {
                        let mut acc = regs.get(xs[0]);
                        for &x in &xs[1..] {
                            acc *= regs.get(x);
                        }
                        regs.set(dst + j, acc);
                    }
                }
            }};
        }
        macro_rules! sums {
            ($w:literal) => {{
                let sg = &signs[run.sgn as usize..run.sgn as usize + count * ($w - 1)];
                for (j, (xs, sg)) in args
                    .chunks_exact($w)
                    .zip(sg.chunks_exact($w - 1))
                    .enumerate()
                {
                    if let (Ok(xs), Ok(sg)) =
                        (<&[F::Ix; $w]>::try_from(xs), <&[f64; $w - 1]>::try_from(sg))
                    {
                        let mut acc = regs.get(xs[0]);
                        for (&x, &s) in xs[1..].iter().zip(sg) {
                            acc += regs.get(x) * s;
                        }
                        regs.set(dst + j, acc);
                    }
                }
            }};
        }
        match run.kind {
            Kind::Mul(k) => match k {
                1 => products!(2),
                2 => products!(3),
                3 => products!(4),
                4 => products!(5),
                5 => products!(6),
                6 => products!(7),
                7 => products!(8),
                _ => products!(9),
            },
            Kind::Sum(k) => match k {
                1 => sums!(2),
                2 => sums!(3),
                3 => sums!(4),
                4 => sums!(5),
                5 => sums!(6),
                6 => sums!(7),
                7 => sums!(8),
                _ => sums!(9),
            },
            Kind::Op(op) => match op {
                Op::Add => binary!(|x: f64, y: f64| x + y),
                Op::Sub => binary!(|x: f64, y: f64| x - y),
                Op::Mul => binary!(|x: f64, y: f64| x * y),
                Op::Div => binary!(|x: f64, y: f64| x / y),
                Op::Neg => unary!(|x: f64| -x),
                Op::Powi(n) => unary!(|x: f64| powi(x, n)),
                Op::Sqrt => unary!(f64::sqrt),
                Op::Powf => binary!(f64::powf),
                Op::Sin => unary!(f64::sin),
                Op::Cos => unary!(f64::cos),
                Op::Tan => unary!(f64::tan),
                Op::Asin => unary!(f64::asin),
                Op::Acos => unary!(f64::acos),
                Op::Atan => unary!(f64::atan),
                Op::Exp => unary!(f64::exp),
                Op::Ln => unary!(f64::ln),
                Op::Abs => unary!(f64::abs),
                Op::Sign => unary!(sign),
                Op::Atan2 => binary!(f64::atan2),
                Op::Min => binary!(f64::min),
                Op::Max => binary!(f64::max),
                Op::Select => {
                    for (j, xs) in args.chunks_exact(3).enumerate() {
                        let v = Op::Select.eval(regs.get(xs[0]), regs.get(xs[1]), regs.get(xs[2]));
                        regs.set(dst + j, v);
                    }
                }
            },
        }
    }
}

impl Program {
    /// Compiles `tape`, whose operands index inputs of the sizes `dims`.
    pub fn new(tape: &Tape, dims: Dims) -> Program {
        let params = 0u32;
        let pre = params + dims.params as u32;
        let time = pre + dims.pre as u32;
        let q = time + 1;
        let qd = q + dims.coords as u32;
        let consts_at = qd + dims.coords as u32;
        let units = units(tape);
        let order = schedule(&units, tape.instrs.len());
        // Constants, deduplicated by their bits, in order of first use.
        let mut consts: Vec<f64> = Vec::new();
        let mut const_reg: HashMap<u64, u32> = HashMap::new();
        let mut constant = |v: f64| -> u32 {
            *const_reg.entry(v.to_bits()).or_insert_with(|| {
                consts.push(v);
                consts_at + consts.len() as u32 - 1
            })
        };
        // Results are numbered in schedule order; registers of results are
        // marked by the high bit and fixed up once the constants are known.
        const RESULT: u32 = 1 << 31;
        let mut position = vec![u32::MAX; tape.instrs.len()];
        for (p, &u) in order.iter().enumerate() {
            position[units.units[u].slot as usize] = p as u32;
        }
        let mut reg = |o: Operand| -> u32 {
            match o {
                Operand::Slot(k) => RESULT | position[k as usize],
                Operand::Const(v) => constant(v),
                Operand::Param(k) => params + k,
                Operand::Pre(k) => pre + k,
                Operand::Coord(i) => q + i,
                Operand::Rate(i) => qd + i,
                Operand::Time => time,
            }
        };
        let mut runs: Vec<Run> = Vec::new();
        let mut idx: Vec<u32> = Vec::with_capacity(units.args.len());
        let mut signs: Vec<f64> = Vec::with_capacity(units.signs.len());
        for (p, &u) in order.iter().enumerate() {
            let unit = &units.units[u];
            match runs.last_mut() {
                Some(r) if r.kind == unit.kind => r.count += 1,
                _ => runs.push(Run {
                    kind: unit.kind,
                    count: 1,
                    at: idx.len() as u32,
                    sgn: signs.len() as u32,
                    dst: RESULT | p as u32,
                }),
            }
            idx.extend(units.args(unit).iter().map(|&o| reg(o)));
            signs.extend(units.signs(unit));
        }
        let mut outputs = vec![0u32; tape.outputs];
        for (k, v) in tape.stores() {
            outputs[k] = reg(v);
        }
        let base = consts_at + consts.len() as u32;
        let fix = |r: &mut u32| {
            if *r & RESULT != 0 {
                *r = base + (*r & !RESULT);
            }
        };
        idx.iter_mut().for_each(fix);
        outputs.iter_mut().for_each(fix);
        runs.iter_mut().for_each(|r| fix(&mut r.dst));
        let used = base + order.len() as u32;
        let idx16 = if (used as usize) <= SMALL {
            idx.iter().map(|&r| r as u16).collect()
        } else {
            Vec::new()
        };
        Program {
            dims,
            consts_at,
            consts,
            used,
            runs,
            idx,
            idx16,
            signs,
            outputs,
        }
    }

    /// Number of outputs.
    pub fn outputs(&self) -> usize {
        self.outputs.len()
    }

    /// Number of runs of one kind (how often the interpreter dispatches).
    pub fn runs(&self) -> usize {
        self.runs.len()
    }

    /// Length of the register file (65,536 entries if the registers in
    /// use fit, so that the loops need no bounds checks).
    pub fn len(&self) -> usize {
        (self.used as usize).max(if self.idx16.is_empty() { 0 } else { SMALL })
    }

    /// Whether the program has no instructions.
    pub fn is_empty(&self) -> bool {
        self.runs.is_empty()
    }

    /// A register file for this program, its constants in place (the
    /// inputs are loaded by the `load_` functions). Zeroed memory: only the
    /// registers in use are touched.
    pub fn registers(&self) -> Vec<f64> {
        let mut r = vec![0.0; self.len()];
        let at = self.consts_at as usize;
        r[at..at + self.consts.len()].copy_from_slice(&self.consts);
        r
    }

    /// Loads the parameters and precomputed values (`dims` of them).
    pub fn load_params(&self, regs: &mut [f64], params: &[f64], pre: &[f64]) {
        let (p, c) = (self.dims.params, self.dims.pre);
        regs[..p].copy_from_slice(&params[..p]);
        regs[p..p + c].copy_from_slice(&pre[..c]);
    }

    /// Loads the time and the state.
    #[inline]
    pub fn load_state(&self, regs: &mut [f64], t: f64, q: &[f64], qd: &[f64]) {
        self.load_time(regs, t);
        self.load_q(regs, q);
        self.load_qd(regs, qd);
    }

    /// Loads the time.
    #[inline]
    pub fn load_time(&self, regs: &mut [f64], t: f64) {
        regs[self.dims.params + self.dims.pre] = t;
    }

    /// Loads the coordinates (`dims.coords` of them).
    #[inline]
    pub fn load_q(&self, regs: &mut [f64], q: &[f64]) {
        let (at, n) = (self.dims.params + self.dims.pre + 1, self.dims.coords);
        regs[at..at + n].copy_from_slice(&q[..n]);
    }

    /// Loads the rates (`dims.coords` of them).
    #[inline]
    pub fn load_qd(&self, regs: &mut [f64], qd: &[f64]) {
        let (at, n) = (self.dims.params + self.dims.pre + 1, self.dims.coords);
        regs[at + n..at + 2 * n].copy_from_slice(&qd[..n]);
    }

    /// Output `k` after [`Program::compute`].
    #[inline]
    pub fn output(&self, regs: &[f64], k: usize) -> f64 {
        regs[self.outputs[k] as usize]
    }

    /// Copies the outputs `from..from + out.len()` after
    /// [`Program::compute`] into `out`.
    #[inline]
    pub fn read(&self, regs: &[f64], from: usize, out: &mut [f64]) {
        for (o, &r) in out.iter_mut().zip(&self.outputs[from..]) {
            *o = regs[r as usize];
        }
    }

    /// Runs the program on a loaded register file (from
    /// [`Program::registers`]); `out[k]` receives output `k`.
    pub fn run(&self, regs: &mut [f64], out: &mut [f64]) {
        self.compute(regs);
        self.read(regs, 0, out);
    }

    /// Performs the instructions on a loaded register file (from
    /// [`Program::registers`]); the outputs are then read with
    /// [`Program::read`] or [`Program::output`].
    pub fn compute(&self, regs: &mut [f64]) {
        let small = (!self.idx16.is_empty())
            .then(|| <&mut [f64; SMALL]>::try_from(&mut *regs).ok())
            .flatten();
        match small {
            Some(r) => execute(r, &self.runs, &self.idx16, &self.signs),
            None => execute(regs, &self.runs, &self.idx, &self.signs),
        }
    }

    /// Loads `inputs` and runs: the convenience form of
    /// [`Program::load_params`], [`Program::load_state`] and
    /// [`Program::run`]. `work` is the register file, made on first use.
    pub fn eval(&self, inputs: &Inputs<'_>, work: &mut Vec<f64>, out: &mut [f64]) {
        if work.len() != self.len() {
            work.resize(self.len(), 0.0);
        }
        let at = self.consts_at as usize;
        work[at..at + self.consts.len()].copy_from_slice(&self.consts);
        self.load_params(work, inputs.params, inputs.pre);
        self.load_state(work, inputs.t, inputs.q, inputs.qd);
        self.run(work, out);
    }
}

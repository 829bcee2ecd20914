//! The interpreter: a tape compiled for evaluation.
//!
//! Every value lives in one register file: the parameters, the
//! precomputed values, the time, the coordinates and rates, the constants,
//! then one register per instruction. The instructions are reordered into
//! runs of one operation each (an instruction joins the run of its
//! operation as soon as its operands are computed), so that the
//! interpreter dispatches once per run instead of once per instruction,
//! and each run is a tight loop over operand indices. Reordering
//! instructions whose operands are already computed changes no value:
//! every instruction still applies the same IEEE operation to the same
//! operands, so the results are those of [`Tape::eval`] and of the
//! generated code, bit for bit.
//!
//! Evaluation allocates nothing once the register file exists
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

/// A run of instructions of one operation: `start..end` in the scheduled
/// order.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Run {
    op: Op,
    start: u32,
    end: u32,
}

/// A tape compiled for evaluation (see the [module documentation](self)).
#[derive(Debug, Clone, PartialEq)]
pub struct Program {
    dims: Dims,
    /// Register of the first constant, and the constants.
    consts_at: u32,
    consts: Vec<f64>,
    /// Register of the first instruction's result.
    base: u32,
    runs: Vec<Run>,
    /// Operand registers of each scheduled instruction.
    a: Vec<u32>,
    b: Vec<u32>,
    c: Vec<u32>,
    /// Register of each output.
    outputs: Vec<u32>,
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
        // Constants, deduplicated by their bits, in order of first use.
        let mut consts: Vec<f64> = Vec::new();
        let mut const_reg: HashMap<u64, u32> = HashMap::new();
        let mut constant = |v: f64| -> u32 {
            *const_reg.entry(v.to_bits()).or_insert_with(|| {
                consts.push(v);
                consts_at + consts.len() as u32 - 1
            })
        };
        let order = schedule(tape);
        let n = tape.instrs.len();
        let mut position = vec![0u32; n];
        for (j, &k) in order.iter().enumerate() {
            position[k as usize] = j as u32;
        }
        // Registers of operands, before `base` is known: results are
        // marked by the high bit and fixed up below.
        const RESULT: u32 = 1 << 31;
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
        let (mut a, mut b, mut c) = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        );
        let mut runs: Vec<Run> = Vec::new();
        for (j, &k) in order.iter().enumerate() {
            let ins = &tape.instrs[k as usize];
            let arity = ins.op.arity();
            a.push(reg(ins.args[0]));
            b.push(if arity > 1 { reg(ins.args[1]) } else { 0 });
            c.push(if arity > 2 { reg(ins.args[2]) } else { 0 });
            match runs.last_mut() {
                Some(r) if r.op == ins.op => r.end = j as u32 + 1,
                _ => runs.push(Run {
                    op: ins.op,
                    start: j as u32,
                    end: j as u32 + 1,
                }),
            }
        }
        let outputs: Vec<u32> = {
            let mut out = vec![0u32; tape.outputs];
            for (k, v) in tape.stores() {
                out[k] = reg(v);
            }
            out
        };
        let base = consts_at + consts.len() as u32;
        let fix = |r: &mut u32| {
            if *r & RESULT != 0 {
                *r = base + (*r & !RESULT);
            }
        };
        for v in [&mut a, &mut b, &mut c] {
            v.iter_mut().for_each(fix);
        }
        let mut outputs = outputs;
        outputs.iter_mut().for_each(fix);
        Program {
            dims,
            consts_at,
            consts,
            base,
            runs,
            a,
            b,
            c,
            outputs,
        }
    }

    /// Number of outputs.
    pub fn outputs(&self) -> usize {
        self.outputs.len()
    }

    /// Number of runs of one operation (how often the interpreter
    /// dispatches).
    pub fn runs(&self) -> usize {
        self.runs.len()
    }

    /// Length of the register file.
    pub fn len(&self) -> usize {
        self.base as usize + self.a.len()
    }

    /// Whether the program has no instructions.
    pub fn is_empty(&self) -> bool {
        self.a.is_empty()
    }

    /// A register file for this program, its constants in place, every
    /// input NaN until loaded.
    pub fn registers(&self) -> Vec<f64> {
        let mut r = vec![f64::NAN; self.len()];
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

    /// Performs the instructions on a loaded register file; the outputs are
    /// then read with [`Program::read`] or [`Program::output`].
    pub fn compute(&self, regs: &mut [f64]) {
        let base = self.base as usize;
        for run in &self.runs {
            let (s, e) = (run.start as usize, run.end as usize);
            let (a, b) = (&self.a[s..e], &self.b[s..e]);
            macro_rules! binary {
                ($f:expr) => {
                    for (j, (&x, &y)) in (s..e).zip(a.iter().zip(b)) {
                        regs[base + j] = $f(regs[x as usize], regs[y as usize]);
                    }
                };
            }
            macro_rules! unary {
                ($f:expr) => {
                    for (j, &x) in (s..e).zip(a) {
                        regs[base + j] = $f(regs[x as usize]);
                    }
                };
            }
            match run.op {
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
                    let c = &self.c[s..e];
                    for (j, ((&x, &y), &z)) in (s..e).zip(a.iter().zip(b).zip(c)) {
                        let v =
                            Op::Select.eval(regs[x as usize], regs[y as usize], regs[z as usize]);
                        regs[base + j] = v;
                    }
                }
            }
        }
    }

    /// Loads `inputs` and runs: the convenience form of
    /// [`Program::load_params`], [`Program::load_state`] and
    /// [`Program::run`]. `work` is the register file, made on first use.
    pub fn eval(&self, inputs: &Inputs<'_>, work: &mut Vec<f64>, out: &mut [f64]) {
        if work.len() != self.len() {
            work.resize(self.len(), f64::NAN);
        }
        let at = self.consts_at as usize;
        work[at..at + self.consts.len()].copy_from_slice(&self.consts);
        self.load_params(work, inputs.params, inputs.pre);
        self.load_state(work, inputs.t, inputs.q, inputs.qd);
        self.run(work, out);
    }
}

/// The order in which the program performs the instructions: runs of one
/// operation, each as long as the dependencies allow. Repeatedly, the
/// operation with the most instructions ready is taken, and its run goes
/// on while instructions of that operation become ready (the next step of
/// a chain of sums joins the run of the sum before it).
fn schedule(tape: &Tape) -> Vec<u32> {
    let n = tape.instrs.len();
    let mut pending = vec![0u32; n];
    let mut users: Vec<Vec<u32>> = vec![Vec::new(); n];
    for (k, ins) in tape.instrs.iter().enumerate() {
        for o in ins.operands() {
            if let Operand::Slot(j) = *o {
                // An instruction reading one value twice waits for it once
                // per read, and is released once per read.
                pending[k] += 1;
                users[j as usize].push(k as u32);
            }
        }
    }
    // Ready instructions by operation, in tape order within each.
    let mut kinds: Vec<Op> = Vec::new();
    let mut ready: Vec<std::collections::VecDeque<u32>> = Vec::new();
    let kind_of = |op: Op,
                   kinds: &mut Vec<Op>,
                   ready: &mut Vec<std::collections::VecDeque<u32>>| {
        match kinds.iter().position(|&k| k == op) {
            Some(i) => i,
            None => {
                kinds.push(op);
                ready.push(Default::default());
                kinds.len() - 1
            }
        }
    };
    for (k, ins) in tape.instrs.iter().enumerate() {
        if pending[k] == 0 {
            let i = kind_of(ins.op, &mut kinds, &mut ready);
            ready[i].push_back(k as u32);
        }
    }
    let mut order = Vec::with_capacity(n);
    while order.len() < n {
        // The operation with the most ready instructions (the first such).
        let Some(i) = (0..kinds.len())
            .filter(|&i| !ready[i].is_empty())
            .max_by_key(|&i| (ready[i].len(), std::cmp::Reverse(i)))
        else {
            break;
        };
        while let Some(k) = ready[i].pop_front() {
            order.push(k);
            for &u in &users[k as usize] {
                pending[u as usize] -= 1;
                if pending[u as usize] == 0 {
                    let j = kind_of(tape.instrs[u as usize].op, &mut kinds, &mut ready);
                    ready[j].push_back(u);
                }
            }
        }
    }
    order
}

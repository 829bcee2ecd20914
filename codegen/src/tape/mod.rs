//! The instruction tape: one generated function as a flat list of IEEE
//! operations, between common subexpression elimination and everything
//! downstream of it.
//!
//! A [`Tape`] is what one generated function computes, in the order it
//! computes it: instruction `k` applies its [`Op`] to its operands and its
//! result is the value [`Operand::Slot`]`(k)`; operands are earlier
//! results, constants, parameters, precomputed values, coordinates, rates
//! and the time. The instructions are grouped into statements
//! ([`Stmt`]): each is one line of the generated Rust, a `let` that names
//! a value, a partial result of a long sum or product, or a store into the
//! function's output. Everything downstream reads the tape:
//!
//! - the Rust renderer ([`crate::emit`]) writes each statement as text;
//! - the operation counts are the [`Op::cost`]s of the instructions;
//! - pieces are cut at statement boundaries, and the values they share are
//!   the named results they read;
//! - the interpreter ([`Tape::eval`], [`Program`]) evaluates the
//!   instructions.
//!
//! # The interpreter is bit-exact
//!
//! The tape records the operations as the generated text performs them:
//! `a - b` is a subtraction, `a / b` a division, `-a * b` a negation of `a`
//! and then a product (never `a + (-1) b` or `a * b^-1`), and a sum or
//! product of several terms is the left-to-right chain of binary
//! operations that Rust's left-associative operators make of the text. The
//! renderer writes exactly these operations with the fewest parentheses
//! Rust needs, so the text parses back to the tape. Evaluating the tape
//! therefore performs the same IEEE operations, on the same operands, in
//! the same dependency order as the compiled function, and gives the same
//! bits, provided the compiler does not change the operations. It does
//! not:
//!
//! - Rust does not contract `a * b + c` into a fused multiply-add, and does
//!   not reassociate floating-point arithmetic;
//! - constants are folded by the CAS before emission, and each literal is
//!   written in the shortest form that reads back to the same `f64`; LLVM
//!   folds only exact identities (`x * 1.0`, `-(-x)`), which change no bits;
//! - `x.powi(n)` with a constant `n` is expanded by LLVM into the
//!   multiplications that [`op::powi`] performs, and `__powidf2` (the call
//!   for a variable exponent) runs the same loop;
//! - a `sin` and a `cos` of the same value may be fused by LLVM into one
//!   `sincos` call, which glibc computes with the same code as the two
//!   separate calls (tested: every shipped model, every function, at random
//!   states, bit for bit).
//!
//! Two NaNs compare equal in these tests; NaN payloads are not part of the
//! contract.

pub mod op;
mod program;

pub use op::{Call, Cost, Op, Power, Prec, Syntax};
pub use program::{Dims, Program};

/// Where an instruction reads a value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Operand {
    /// The result of instruction `k` of the same tape.
    Slot(u32),
    /// A constant.
    Const(f64),
    /// Parameter `k` of the model, in spec order.
    Param(u32),
    /// Precomputed value `k` (a subexpression of the parameters alone,
    /// computed by the model's `precompute` tape).
    Pre(u32),
    /// Generalized coordinate `i`.
    Coord(u32),
    /// Rate of coordinate `i`.
    Rate(u32),
    /// The time.
    Time,
}

/// One instruction: an operation and its operands (those past the
/// operation's [`Op::arity`] are unused).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Instr {
    /// The operation.
    pub op: Op,
    /// The operands.
    pub args: [Operand; 3],
}

impl Instr {
    /// What the instruction costs in the operation counts.
    pub fn cost(&self) -> Cost {
        self.op.cost()
    }

    /// The operands the operation reads.
    pub fn operands(&self) -> &[Operand] {
        &self.args[..self.op.arity()]
    }
}

/// What a statement does with its value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bind {
    /// `let x<node> = ...;`: a value that later statements read by name
    /// (the name is the id of the CAS node it computes).
    Let(u32),
    /// `let x<node>_<k> = ...;`: a partial result of a long sum or product
    /// of node `node`, read by the next statements of the same node only.
    Part(u32, u32),
    /// Stores the value into output `k` of the function (an entry of a
    /// matrix or vector in row-major order, or the returned value of a
    /// scalar function).
    Store(u32),
}

/// One statement: the instructions `start..end` of the tape (the previous
/// statement's `end` is this one's start), the value they make, and what
/// is done with it. The instructions of a statement are those written
/// inline in its line; a store of a value computed earlier has none.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stmt {
    /// One past the last instruction of the statement.
    pub end: u32,
    /// The value of the statement.
    pub value: Operand,
    /// What is done with it.
    pub bind: Bind,
}

/// The values a tape reads besides its own results.
#[derive(Debug, Clone, Copy)]
pub struct Inputs<'a> {
    /// The parameters, in spec order.
    pub params: &'a [f64],
    /// The precomputed values.
    pub pre: &'a [f64],
    /// The time.
    pub t: f64,
    /// The coordinates.
    pub q: &'a [f64],
    /// The rates.
    pub qd: &'a [f64],
}

impl Inputs<'_> {
    /// The value of an operand that is not a slot (a slot reads `slots`).
    #[inline]
    pub fn get(&self, o: Operand, slots: &[f64]) -> f64 {
        match o {
            Operand::Slot(k) => slots[k as usize],
            Operand::Const(v) => v,
            Operand::Param(k) => self.params[k as usize],
            Operand::Pre(k) => self.pre[k as usize],
            Operand::Coord(i) => self.q[i as usize],
            Operand::Rate(i) => self.qd[i as usize],
            Operand::Time => self.t,
        }
    }
}

/// One generated function as instructions and statements (see the
/// [module documentation](self)).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Tape {
    /// The instructions, in the order the generated code performs them.
    pub instrs: Vec<Instr>,
    /// The statements, in order; together they cover every instruction.
    pub stmts: Vec<Stmt>,
    /// Number of outputs (every output is stored by exactly one statement).
    pub outputs: usize,
}

impl Tape {
    /// The instructions of statement `k`.
    pub fn stmt_instrs(&self, k: usize) -> &[Instr] {
        let start = if k == 0 { 0 } else { self.stmts[k - 1].end };
        &self.instrs[start as usize..self.stmts[k].end as usize]
    }

    /// The range of instruction indices of statement `k`.
    pub fn stmt_range(&self, k: usize) -> std::ops::Range<usize> {
        let start = if k == 0 { 0 } else { self.stmts[k - 1].end };
        start as usize..self.stmts[k].end as usize
    }

    /// The stores: `(output, value)` in statement order.
    pub fn stores(&self) -> impl Iterator<Item = (usize, Operand)> + '_ {
        self.stmts.iter().filter_map(|s| match s.bind {
            Bind::Store(k) => Some((k as usize, s.value)),
            _ => None,
        })
    }

    /// Evaluates the tape: `out[k]` receives output `k`. `slots` is
    /// working memory, resized to the number of instructions (it does not
    /// allocate once it is large enough). Bit for bit what the generated
    /// function computes (see the [module documentation](self)).
    pub fn eval(&self, inputs: &Inputs<'_>, slots: &mut Vec<f64>, out: &mut [f64]) {
        if slots.len() < self.instrs.len() {
            slots.resize(self.instrs.len(), 0.0);
        }
        for (k, ins) in self.instrs.iter().enumerate() {
            let [a, b, c] = ins.args;
            let v = ins.op.eval(
                inputs.get(a, slots),
                inputs.get(b, slots),
                inputs.get(c, slots),
            );
            slots[k] = v;
        }
        for (k, v) in self.stores() {
            out[k] = inputs.get(v, slots);
        }
    }

    /// Evaluates the tape and the rounding-error magnitude of every output
    /// ([`Op::magnitude`]; inputs have the magnitude of their value): a
    /// scale for comparing the result with another evaluation of the same
    /// mathematics (the CAS interpreter), which may round differently by
    /// about `eps` times the magnitude.
    pub fn eval_with_magnitude(&self, inputs: &Inputs<'_>, out: &mut [f64], mag: &mut [f64]) {
        let n = self.instrs.len();
        let (mut v, mut m) = (vec![0.0; n], vec![0.0; n]);
        let get = |o: Operand, v: &[f64], m: &[f64]| match o {
            Operand::Slot(k) => (v[k as usize], m[k as usize]),
            o => {
                let x = inputs.get(o, v);
                (x, x.abs())
            }
        };
        for (k, ins) in self.instrs.iter().enumerate() {
            let mut x = [0.0; 3];
            let mut mx = [0.0; 3];
            for (j, &o) in ins.operands().iter().enumerate() {
                (x[j], mx[j]) = get(o, &v, &m);
            }
            v[k] = ins.op.eval(x[0], x[1], x[2]);
            m[k] = ins.op.magnitude(x, mx, v[k]);
        }
        for (k, o) in self.stores() {
            (out[k], mag[k]) = get(o, &v, &m);
        }
    }
}

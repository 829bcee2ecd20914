//! The Rust text of a tape: each statement one line, each operation
//! written as [`Op::syntax`] says with the fewest parentheses Rust's
//! precedence needs, so that the text parses back to the same operations
//! in the same order (see [`crate::tape`]).

use std::fmt::Write as _;

use crate::tape::{Bind, Instr, Operand, Prec, Syntax, Tape};

/// How a slot is written where it is read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Name {
    /// In place: the instruction's text, inline.
    Inline,
    /// `x<node>`.
    Node(u32),
    /// `x<node>_<k>`.
    Part(u32, u32),
}

/// The names of the slots of `tape` that statements bind.
pub(crate) fn names_of(tape: &Tape) -> Vec<Name> {
    let mut names = vec![Name::Inline; tape.instrs.len()];
    for s in &tape.stmts {
        if let Operand::Slot(k) = s.value {
            match s.bind {
                Bind::Let(id) => names[k as usize] = Name::Node(id),
                Bind::Part(id, j) => names[k as usize] = Name::Part(id, j),
                Bind::Store(_) => {}
            }
        }
    }
    names
}

/// Writes expressions of a tape.
#[derive(Clone, Copy)]
pub(crate) struct Render<'a> {
    /// The instructions.
    pub instrs: &'a [Instr],
    /// How each slot is written.
    pub names: &'a [Name],
    /// The parameter names, in spec order (`p.<name>`).
    pub params: &'a [String],
}

/// Where text is written: a string, or a counter of its length.
pub(crate) trait Sink {
    /// Appends `s`.
    fn str(&mut self, s: &str);
    /// Appends the decimal digits of `v`.
    fn u32(&mut self, v: u32);
    /// Appends a number ([`write_number`]).
    fn number(&mut self, v: f64);
    /// The length of the text of inline slot `k` if it is known already
    /// (counted, not written).
    fn known(&mut self, _k: u32) -> Option<usize> {
        None
    }
    /// Counts `n` more bytes (only called after [`Sink::known`]).
    fn skip(&mut self, _n: usize) {}
}

impl Sink for String {
    fn str(&mut self, s: &str) {
        self.push_str(s);
    }
    fn u32(&mut self, v: u32) {
        push_u32(self, v);
    }
    fn number(&mut self, v: f64) {
        write_number(self, v);
    }
}

/// Counts the length of what would be written; the lengths of some inline
/// slots are given by `known`.
pub(crate) struct Count<'a> {
    pub len: usize,
    pub known: &'a dyn Fn(u32) -> Option<usize>,
    pub buf: &'a mut String,
}

impl Sink for Count<'_> {
    fn str(&mut self, s: &str) {
        self.len += s.len();
    }
    fn u32(&mut self, v: u32) {
        self.len += digits(v);
    }
    fn number(&mut self, v: f64) {
        self.buf.clear();
        write_number(self.buf, v);
        self.len += self.buf.len();
    }
    fn known(&mut self, k: u32) -> Option<usize> {
        (self.known)(k)
    }
    fn skip(&mut self, n: usize) {
        self.len += n;
    }
}

/// Appends the decimal digits of `v` (the hot path of writing names).
#[inline]
pub(crate) fn push_u32(s: &mut String, v: u32) {
    s.push_str(itoa::Buffer::new().format(v));
}

/// Number of decimal digits of `v`.
pub(crate) fn digits(mut v: u32) -> usize {
    let mut d = 1;
    while v >= 10 {
        v /= 10;
        d += 1;
    }
    d
}

/// A float literal as `proc_macro2` writes an unsuffixed one (`1.0`,
/// `0.25`), in exponent form where that is much shorter (`1e300`). The
/// text reads back to the same `f64`.
pub(crate) fn write_float(s: &mut String, v: f64) {
    let start = s.len();
    let _ = write!(s, "{v}");
    if s.len() - start > 24 {
        s.truncate(start);
        let _ = write!(s, "{v:e}");
    } else if !s[start..].contains('.') {
        s.push_str(".0");
    }
}

/// A number: `f64::NAN`, `f64::INFINITY`, `-2.5`, `1.0`.
pub(crate) fn write_number(s: &mut String, v: f64) {
    if v.is_nan() {
        s.push_str("f64::NAN");
    } else if v.is_infinite() {
        s.push_str(if v > 0.0 {
            "f64::INFINITY"
        } else {
            "f64::NEG_INFINITY"
        });
    } else if v < 0.0 {
        s.push('-');
        write_float(s, -v);
    } else {
        write_float(s, v);
    }
}

/// Binding strength of a written number.
fn number_prec(v: f64) -> Prec {
    if v < 0.0 && v.is_finite() {
        Prec::Unary
    } else {
        Prec::Atom
    }
}

impl Render<'_> {
    /// Binding strength of `o` as written.
    #[inline]
    pub fn prec(&self, o: Operand) -> Prec {
        match o {
            Operand::Slot(k) => match self.names[k as usize] {
                Name::Inline => self.instrs[k as usize].op.prec(),
                _ => Prec::Atom,
            },
            Operand::Const(v) => number_prec(v),
            _ => Prec::Atom,
        }
    }

    /// Writes `o` with at least binding strength `min`.
    pub fn expr<S: Sink>(&self, s: &mut S, o: Operand, min: Prec) {
        let paren = self.prec(o) < min;
        if paren {
            s.str("(");
        }
        match o {
            Operand::Slot(k) => match self.names[k as usize] {
                Name::Inline => match s.known(k) {
                    Some(n) => s.skip(n),
                    None => self.instr(s, &self.instrs[k as usize]),
                },
                Name::Node(id) => {
                    s.str("x");
                    s.u32(id);
                }
                Name::Part(id, j) => {
                    s.str("x");
                    s.u32(id);
                    s.str("_");
                    s.u32(j);
                }
            },
            Operand::Const(v) => s.number(v),
            Operand::Param(k) => {
                s.str("p.");
                s.str(&self.params[k as usize]);
            }
            Operand::Pre(k) => {
                s.str("c[");
                s.u32(k);
                s.str("]");
            }
            Operand::Coord(i) => {
                s.str("q[");
                s.u32(i);
                s.str("]");
            }
            Operand::Rate(i) => {
                s.str("qd[");
                s.u32(i);
                s.str("]");
            }
            Operand::Time => s.str("t"),
        }
        if paren {
            s.str(")");
        }
    }

    /// Writes the receiver of a method call: a number literal with its
    /// type (`0.0_f64.max(x)`: `0.0.max(x)` leaves the float type open).
    fn receiver<S: Sink>(&self, s: &mut S, a: Operand) {
        match a {
            Operand::Const(v) if v.is_finite() => {
                let paren = v < 0.0;
                if paren {
                    s.str("(");
                }
                s.number(v);
                s.str("_f64");
                if paren {
                    s.str(")");
                }
            }
            _ => self.expr(s, a, Prec::Atom),
        }
    }

    /// Writes one instruction at its own binding strength.
    pub fn instr<S: Sink>(&self, s: &mut S, ins: &Instr) {
        let [a, b, c] = ins.args;
        match ins.op.syntax() {
            Syntax::Infix(op, left, right) => {
                self.expr(s, a, left);
                s.str(op);
                self.expr(s, b, right);
            }
            Syntax::Neg => {
                s.str("-");
                self.expr(s, a, Prec::Unary);
            }
            Syntax::Method(name) => {
                self.receiver(s, a);
                s.str(".");
                s.str(name);
                s.str("()");
            }
            Syntax::Method2(name) => {
                self.receiver(s, a);
                s.str(".");
                s.str(name);
                s.str("(");
                self.expr(s, b, Prec::Sum);
                s.str(")");
            }
            Syntax::Powi(n) => {
                self.receiver(s, a);
                s.str(".powi(");
                s.u32(n);
                s.str(")");
            }
            Syntax::Sign => {
                s.str("if ");
                self.expr(s, a, Prec::Atom);
                s.str(" > 0.0 { 1.0 } else if ");
                self.expr(s, a, Prec::Atom);
                s.str(" < 0.0 { -1.0 } else { 0.0 }");
            }
            Syntax::Select => {
                s.str("if ");
                self.expr(s, a, Prec::Sum);
                s.str(" > 0.0 { ");
                self.block_expr(s, b);
                s.str(" } else { ");
                self.block_expr(s, c);
                s.str(" }");
            }
        }
    }

    /// Writes `o` as the value of a block (a branch of an `if`, or the
    /// returned value of a body), in parentheses where it needs them
    /// ([`Render::block_needs_parens`]).
    pub fn block_expr<S: Sink>(&self, s: &mut S, o: Operand) {
        if self.block_needs_parens(o) {
            s.str("(");
            self.expr(s, o, Prec::Sum);
            s.str(")");
        } else {
            self.expr(s, o, Prec::Sum);
        }
    }

    /// Whether `o`, written as the value of a block, needs parentheses: it
    /// opens with an `if` but is more than that `if` (at the start of a
    /// statement, `if ...` ends at its closing brace, and `if a { b } else
    /// { c } + d` would be an `if` statement followed by `+d`).
    pub fn block_needs_parens(&self, o: Operand) -> bool {
        let is_if = matches!(o, Operand::Slot(k) if self.names[k as usize] == Name::Inline
            && matches!(self.instrs[k as usize].op.syntax(), Syntax::Sign | Syntax::Select));
        !is_if && self.opens_with_if(o)
    }

    /// Whether the text of `o` written inline starts with an `if` (its
    /// leftmost operand, followed to the bottom, is a selection or a sign).
    fn opens_with_if(&self, o: Operand) -> bool {
        let mut o = o;
        loop {
            let Operand::Slot(k) = o else { return false };
            if self.names[k as usize] != Name::Inline {
                return false;
            }
            let ins = &self.instrs[k as usize];
            match ins.op.syntax() {
                Syntax::Sign | Syntax::Select => return true,
                // A parenthesized operand does not open the text.
                Syntax::Infix(_, left, _) if self.prec(ins.args[0]) >= left => o = ins.args[0],
                Syntax::Method(_) | Syntax::Method2(_) | Syntax::Powi(_)
                    if !matches!(ins.args[0], Operand::Const(_)) =>
                {
                    o = ins.args[0]
                }
                _ => return false,
            }
        }
    }

    /// The length of `o` written at strength `min`; `known` gives the
    /// lengths of some inline slots.
    pub fn len(
        &self,
        buf: &mut String,
        o: Operand,
        min: Prec,
        known: &dyn Fn(u32) -> Option<usize>,
    ) -> usize {
        let mut c = Count { len: 0, known, buf };
        self.expr(&mut c, o, min);
        c.len
    }
}

/// What a body stores into, for writing its store statements.
pub(crate) trait Stores {
    /// The text before stored value `k` (`a[0][1] = `); empty for the
    /// returned value of a scalar function.
    fn write_prefix(&self, k: usize, out: &mut String);
    /// Whether the body ends in its value instead of storing it.
    fn tail(&self) -> bool;
}

/// Writes statement `k` of `tape` as one line at `indent`.
pub(crate) fn statement(
    r: &Render<'_>,
    tape: &Tape,
    k: usize,
    stores: &dyn Stores,
    indent: usize,
    out: &mut String,
) {
    let st = &tape.stmts[k];
    for _ in 0..indent {
        out.push(' ');
    }
    match st.bind {
        Bind::Let(id) => {
            out.push_str("let x");
            push_u32(out, id);
            out.push_str(" = ");
        }
        Bind::Part(id, j) => {
            out.push_str("let x");
            push_u32(out, id);
            out.push('_');
            push_u32(out, j);
            out.push_str(" = ");
        }
        Bind::Store(j) => stores.write_prefix(j as usize, out),
    }
    let tail = stores.tail() && matches!(st.bind, Bind::Store(_));
    match (st.bind, st.value) {
        // The value the statement names is written out here.
        (Bind::Let(_) | Bind::Part(..), Operand::Slot(v)) => r.instr(out, &tape.instrs[v as usize]),
        _ if tail => r.block_expr(out, st.value),
        _ => r.expr(out, st.value, Prec::Sum),
    }
    if !tail {
        out.push(';');
    }
    out.push('\n');
}

/// The statements of `tape` from `lo` to `hi` as lines at `indent`.
pub(crate) fn statements(
    r: &Render<'_>,
    tape: &Tape,
    (lo, hi): (usize, usize),
    stores: &dyn Stores,
    indent: usize,
    out: &mut String,
) {
    for k in lo..hi {
        statement(r, tape, k, stores, indent, out);
    }
}

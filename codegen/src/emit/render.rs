//! The Rust text of a tape: each operation written as [`Op::syntax`] says
//! with the fewest parentheses Rust's precedence needs, so that the text
//! parses back to the same operations in the same order (see
//! [`crate::tape`]).
//!
//! The text is laid out as prettyplease lays out the whole file, so that
//! formatting the output again changes nothing (tested). A statement that
//! fits on one line ([`ONE_LINE`] columns, below prettyplease's margin) is
//! written as that line, which is what prettyplease makes of it; a longer
//! one is handed to prettyplease, which breaks it as it breaks every
//! expression. Which values are named is decided before, from the
//! expressions alone (`cse.rs`); the layout only decides where lines break.
//!
//! [`Op::syntax`]: crate::tape::Op::syntax

use std::fmt::Write as _;

use crate::tape::{Bind, Instr, Operand, Prec, Syntax, Tape};

use super::layout;

/// Width of a statement's line at most, indentation included, for it to be
/// written as one line: prettyplease (margin 89 columns) keeps such a line
/// as it is.
pub(crate) const ONE_LINE: usize = 86;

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

/// Appends the decimal digits of `v` (the hot path of writing names).
#[inline]
pub(crate) fn push_u32(s: &mut String, v: u32) {
    s.push_str(itoa::Buffer::new().format(v));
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
    pub fn expr(&self, s: &mut String, o: Operand, min: Prec) {
        let paren = self.prec(o) < min;
        if paren {
            s.push('(');
        }
        match o {
            Operand::Slot(k) => match self.names[k as usize] {
                Name::Inline => self.instr(s, &self.instrs[k as usize]),
                Name::Node(id) => {
                    s.push('x');
                    push_u32(s, id);
                }
                Name::Part(id, j) => {
                    s.push('x');
                    push_u32(s, id);
                    s.push('_');
                    push_u32(s, j);
                }
            },
            Operand::Const(v) => write_number(s, v),
            Operand::Param(k) => {
                s.push_str("p.");
                s.push_str(&self.params[k as usize]);
            }
            Operand::Pre(k) => {
                s.push_str("c[");
                push_u32(s, k);
                s.push(']');
            }
            Operand::Coord(i) => {
                s.push_str("q[");
                push_u32(s, i);
                s.push(']');
            }
            Operand::Rate(i) => {
                s.push_str("qd[");
                push_u32(s, i);
                s.push(']');
            }
            Operand::Time => s.push('t'),
        }
        if paren {
            s.push(')');
        }
    }

    /// Writes the receiver of a method call: a number literal with its
    /// type (`0.0_f64.max(x)`: `0.0.max(x)` leaves the float type open).
    fn receiver(&self, s: &mut String, a: Operand) {
        match a {
            Operand::Const(v) if v.is_finite() => {
                let paren = v < 0.0;
                if paren {
                    s.push('(');
                }
                write_number(s, v);
                s.push_str("_f64");
                if paren {
                    s.push(')');
                }
            }
            _ => self.expr(s, a, Prec::Atom),
        }
    }

    /// Writes one instruction at its own binding strength.
    pub fn instr(&self, s: &mut String, ins: &Instr) {
        let [a, b, c] = ins.args;
        match ins.op.syntax() {
            Syntax::Infix(op, left, right) => {
                self.expr(s, a, left);
                s.push_str(op);
                self.expr(s, b, right);
            }
            Syntax::Neg => {
                s.push('-');
                self.expr(s, a, Prec::Unary);
            }
            Syntax::Method(name) => {
                self.receiver(s, a);
                s.push('.');
                s.push_str(name);
                s.push_str("()");
            }
            Syntax::Method2(name) => {
                self.receiver(s, a);
                s.push('.');
                s.push_str(name);
                s.push('(');
                self.expr(s, b, Prec::Sum);
                s.push(')');
            }
            Syntax::Powi(n) => {
                self.receiver(s, a);
                s.push_str(".powi(");
                push_u32(s, n);
                s.push(')');
            }
            Syntax::Sign => {
                s.push_str("if ");
                self.expr(s, a, Prec::Atom);
                s.push_str(" > 0.0 { 1.0 } else if ");
                self.expr(s, a, Prec::Atom);
                s.push_str(" < 0.0 { -1.0 } else { 0.0 }");
            }
            Syntax::Select => {
                s.push_str("if ");
                self.expr(s, a, Prec::Sum);
                s.push_str(" > 0.0 { ");
                self.block_expr(s, b);
                s.push_str(" } else { ");
                self.block_expr(s, c);
                s.push_str(" }");
            }
        }
    }

    /// Writes `o` as the value of a block (a branch of an `if`, or the
    /// returned value of a body), in parentheses where it needs them
    /// ([`Render::block_needs_parens`]).
    pub fn block_expr(&self, s: &mut String, o: Operand) {
        if self.block_needs_parens(o) {
            s.push('(');
            self.expr(s, o, Prec::Sum);
            s.push(')');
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
}

/// The place a value is stored in: an array and one or two indices
/// (`a`, 1, `Some(2)` for `a[1][2]`).
pub(crate) type Place = (&'static str, usize, Option<usize>);

/// What a body stores into, for writing its store statements.
pub(crate) trait Stores {
    /// The place of stored value `k`; `None` for the returned value of a
    /// scalar function.
    fn place(&self, k: usize) -> Option<Place>;
    /// Whether the body ends in its value instead of storing it.
    fn tail(&self) -> bool;
}

/// Appends `a[i][j] = ` for `place`.
pub(crate) fn write_place(out: &mut String, (array, i, j): Place) {
    out.push_str(array);
    for i in std::iter::once(i).chain(j) {
        out.push('[');
        out.push_str(itoa::Buffer::new().format(i));
        out.push(']');
    }
    out.push_str(" = ");
}

/// Writes statement `k` of `tape` at `indent` (a multiple of 4: 4 in a
/// function of the file, 8 in a function of a module), laid out as
/// prettyplease lays it out there.
pub(crate) fn statement(
    r: &Render<'_>,
    tape: &Tape,
    k: usize,
    stores: &dyn Stores,
    indent: usize,
    out: &mut String,
) {
    let start = out.len();
    for _ in 0..indent {
        out.push(' ');
    }
    line(r, tape, k, stores, out);
    if out.len() - start > ONE_LINE {
        out.truncate(start);
        layout::statement(r, tape, k, stores, indent, out);
    } else {
        out.push('\n');
    }
}

/// Writes statement `k` of `tape` on one line, without indentation.
pub(crate) fn line(r: &Render<'_>, tape: &Tape, k: usize, stores: &dyn Stores, out: &mut String) {
    let st = &tape.stmts[k];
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
        Bind::Store(j) => {
            if let Some(place) = stores.place(j as usize) {
                write_place(out, place);
            }
        }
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
}

/// The statements of `tape` from `lo` to `hi` at `indent`.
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

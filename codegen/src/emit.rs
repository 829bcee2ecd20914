//! Emission: CAS expressions to flat, allocation-free Rust functions.
//!
//! Each generated function takes the parameters, the time and the state and
//! writes into fixed-size arrays. Its body is a list of `let` bindings, one
//! per subexpression used more than once (common subexpression elimination
//! is a walk over the DAG's ids, children first), followed by the stores.
//! Only CAS nodes become code: parameter fields and string literals are the
//! only places a spec's names appear, and those names are validated
//! identifiers.
//!
//! The output is formatted as `prettyplease` formats it, without paying for a
//! round trip through `syn` on the bulk of it: the items around the bodies
//! (structs, the model's description, signatures, the trait impl) are built
//! with `quote` and formatted by `prettyplease`, each body standing in as a
//! placeholder statement; the bodies are written as text directly, one
//! statement per line, every line kept under the formatter's margin (a long
//! expression gets its subexpressions bound to names, a long sum or product
//! is split into partial results), so formatting the whole file again changes
//! nothing (tested).
//!
//! A function whose body would exceed [`EmitOptions::piece_ops`] operations
//! is split into pieces: private `#[inline(never)]` functions over
//! consecutive groups of its outputs, each with its own CSE, called in turn.
//! Compile time grows faster than linearly with the size of one function, so
//! bounded pieces keep large models buildable, at the price of recomputing
//! what pieces share (counted in the statistics).

use std::fmt::Write as _;

use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};

use crate::cas::{Cas, Func, Id, Node, SymKind};

/// Width of emitted body lines at most, indentation included: below
/// prettyplease's margin (89 columns), so that it would keep each on one line.
const LINE_WIDTH: usize = 86;

/// Longest expression written inline in another; a longer one gets a name.
const INLINE_MAX: usize = 48;

/// Options of emission.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EmitOptions {
    /// Operations (after CSE) one function body may hold before the function
    /// is split into pieces. The launcher's largest function has about 3,000.
    pub piece_ops: usize,
}

impl Default for EmitOptions {
    fn default() -> Self {
        Self { piece_ops: 8_000 }
    }
}

/// Operation counts of one function.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct OpCounts {
    /// Additions and subtractions.
    pub adds: f64,
    /// Multiplications (including those of integer powers).
    pub muls: f64,
    /// Divisions.
    pub divs: f64,
    /// Calls of elementary functions (sin, cos, sqrt, powf, ...).
    pub calls: f64,
    /// Selections (if, min, max, sign).
    pub selects: f64,
    /// The calls by function, in the order of [`CALL_NAMES`].
    pub calls_by_function: [f64; CALL_NAMES.len()],
}

/// The elementary functions a generated body calls, as counted in
/// [`OpCounts::calls_by_function`].
pub const CALL_NAMES: [&str; 11] = [
    "sin", "cos", "tan", "asin", "acos", "atan", "exp", "ln", "sqrt", "powf", "atan2",
];

impl OpCounts {
    /// All operations.
    pub fn total(&self) -> f64 {
        self.adds + self.muls + self.divs + self.calls + self.selects
    }

    fn add_scaled(&mut self, o: &OpCounts, k: f64) {
        self.adds += o.adds * k;
        self.muls += o.muls * k;
        self.divs += o.divs * k;
        self.calls += o.calls * k;
        self.selects += o.selects * k;
        for (a, b) in self.calls_by_function.iter_mut().zip(&o.calls_by_function) {
            *a += b * k;
        }
    }

    fn call(&mut self, name: &str) {
        self.calls += 1.0;
        if let Some(k) = CALL_NAMES.iter().position(|&n| n == name) {
            self.calls_by_function[k] += 1.0;
        }
    }

    /// The calls by function, the nonzero ones, as `sin 4, cos 4`.
    pub fn calls_text(&self) -> String {
        let parts: Vec<String> = CALL_NAMES
            .iter()
            .zip(&self.calls_by_function)
            .filter(|(_, &c)| c != 0.0)
            .map(|(n, c)| format!("{n} {c}"))
            .collect();
        if parts.is_empty() {
            "-".to_string()
        } else {
            parts.join(", ")
        }
    }
}

impl std::fmt::Display for OpCounts {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} add, {} mul, {} div, {} call ({}), {} select",
            self.adds,
            self.muls,
            self.divs,
            self.calls,
            self.calls_text(),
            self.selects
        )
    }
}

/// No precomputed value.
const NONE: u32 = u32::MAX;

/// Precomputed parameter-only nodes: dense by node index, the slot in the
/// model's `c` array or [`NONE`]. Empty when nothing is hoisted.
///
/// It also carries the operations of every node under this hoisting
/// ([`node_ops`], tabulated once per model), which the walks read often.
#[derive(Clone, Copy)]
struct Hoist<'a> {
    slots: &'a [u32],
    ops: &'a [OpCounts],
}

impl Hoist<'_> {
    fn get(self, id: Id) -> Option<u32> {
        match self.slots.get(id.index()) {
            Some(&k) if k != NONE => Some(k),
            _ => None,
        }
    }

    fn ops(self, id: Id) -> OpCounts {
        self.ops[id.index()]
    }
}

/// Operations of a product; factors for which `named` holds are values
/// already computed (precomputed or bound), which it multiplies by, also
/// when they are reciprocals.
fn mul_ops(cas: &Cas, fs: &[Id], named: impl Fn(Id) -> bool) -> OpCounts {
    let mut o = OpCounts::default();
    let mut num = 0usize;
    let mut den = 0usize;
    for &f in fs {
        if named(f) {
            num += 1;
        } else if cas.is_const(f, -1.0) {
        } else if is_reciprocal(cas, f) {
            den += 1;
        } else {
            num += 1;
        }
    }
    o.muls = num.saturating_sub(1) as f64 + den.saturating_sub(1) as f64;
    if den > 0 {
        o.divs = 1.0;
    }
    o
}

/// A power with a negative constant exponent: a denominator when it is
/// written inside a product.
fn is_reciprocal(cas: &Cas, id: Id) -> bool {
    matches!(cas.node(id), Node::Pow(_, e) if cas.as_const(*e).is_some_and(|e| e < 0.0))
}

/// [`node_ops`] of every node of the arena.
fn ops_table(cas: &Cas, slots: &[u32]) -> Vec<OpCounts> {
    (0..cas.len())
        .map(|i| node_ops(cas, Id(i as u32), slots))
        .collect()
}

/// Operations of one node, its children taken as given; factors with a
/// slot in `slots` are precomputed values (a reciprocal there is a
/// multiplication).
fn node_ops(cas: &Cas, id: Id, slots: &[u32]) -> OpCounts {
    let hoist = Hoist { slots, ops: &[] };
    let mut o = OpCounts::default();
    match cas.node(id) {
        Node::Const(_) | Node::Sym(_) => {}
        Node::Add(ts) => o.adds = (ts.len() - 1) as f64,
        Node::Mul(fs) => o = mul_ops(cas, fs, |f| hoist.get(f).is_some()),
        Node::Pow(_, e) => match cas.as_const(*e) {
            Some(v) => {
                let a = v.abs();
                if a == 1.0 {
                } else if a.fract() == 0.0 && a <= 64.0 {
                    // powi by repeated squaring.
                    let n = a as u32;
                    o.muls = (31 - n.leading_zeros() + n.count_ones() - 1) as f64;
                } else if a == 0.5 {
                    o.call("sqrt");
                } else {
                    o.call("powf");
                }
                // Written `1.0 / ...` on its own; inside a product it is a
                // denominator and the product's division does it (the
                // walks that count take that off, [`is_reciprocal`]).
                if v < 0.0 {
                    o.divs = 1.0;
                }
            }
            None => o.call("powf"),
        },
        Node::Func(Func::Abs, _) => o.selects = 1.0,
        Node::Func(Func::Sign, _) => o.selects = 1.0,
        Node::Func(Func::Ln, _) => o.call("ln"),
        Node::Func(f, _) => o.call(f.name()),
        Node::Atan2(..) => o.call("atan2"),
        Node::Min(..) | Node::Max(..) | Node::IfPos(..) => o.selects = 1.0,
    }
    o
}

/// Per-node working arrays of one model's emission, reused by every body:
/// an entry is valid for the body whose stamp it carries.
struct Scratch {
    mark: Vec<u32>,
    uses: Vec<u32>,
    bound: Vec<u32>,
    /// Text of a node written inline, valid where `has_text` is the stamp.
    texts: Vec<String>,
    has_text: Vec<u32>,
    /// Operations a node's text holds when written inline (itself and its
    /// inline subexpressions), for cutting a body into pieces.
    icost: Vec<f64>,
    occ: Vec<f64>,
    stamp: u32,
    stack: Vec<Id>,
}

thread_local! {
    static SCRATCH: std::cell::RefCell<Scratch> = const {
        std::cell::RefCell::new(Scratch {
            mark: Vec::new(),
            uses: Vec::new(),
            bound: Vec::new(),
            texts: Vec::new(),
            has_text: Vec::new(),
            icost: Vec::new(),
            occ: Vec::new(),
            stamp: 0,
            stack: Vec::new(),
        })
    };
}

/// Runs `f` with this thread's scratch arrays, grown to `n` nodes. Stamps
/// only increase, so entries left by earlier bodies (of any arena) are
/// stale by construction.
fn with_scratch<R>(n: usize, f: impl FnOnce(&mut Scratch) -> R) -> R {
    SCRATCH.with(|cell| {
        let mut sc = cell.borrow_mut();
        if sc.mark.len() < n {
            sc.mark.resize(n, 0);
            sc.uses.resize(n, 0);
            sc.bound.resize(n, 0);
            sc.texts.resize(n, String::new());
            sc.has_text.resize(n, 0);
            sc.icost.resize(n, 0.0);
            sc.occ.resize(n, 0.0);
        }
        f(&mut sc)
    })
}

impl Scratch {
    fn next_stamp(&mut self) -> u32 {
        self.stamp += 1;
        self.stamp
    }

    /// Nodes reachable from `roots` without descending into hoisted nodes,
    /// in increasing id order (children first); marks them with a new stamp
    /// and clears their use counts.
    fn collect(&mut self, cas: &Cas, roots: &[Id], hoist: Hoist<'_>) -> (u32, Vec<Id>) {
        let stamp = self.next_stamp();
        let mut out = Vec::new();
        let mut stack = std::mem::take(&mut self.stack);
        stack.clear();
        stack.extend_from_slice(roots);
        while let Some(n) = stack.pop() {
            let i = n.index();
            if self.mark[i] == stamp {
                continue;
            }
            self.mark[i] = stamp;
            self.uses[i] = 0;
            out.push(n);
            if hoist.get(n).is_some() {
                continue;
            }
            cas.each_child(n, |c| stack.push(c));
        }
        self.stack = stack;
        out.sort_unstable();
        (stamp, out)
    }

    /// Operations of `roots` written out as trees, without CSE and without
    /// hoisting: occurrence counts over the DAG, parents first.
    fn tree_ops(&mut self, cas: &Cas, roots: &[Id], plain: Hoist<'_>) -> OpCounts {
        let (_, full) = self.collect(cas, roots, plain);
        for &id in &full {
            self.occ[id.index()] = 0.0;
        }
        for &r in roots {
            self.occ[r.index()] += 1.0;
        }
        let mut before = OpCounts::default();
        // Reciprocals written as denominators of products: no division of
        // their own.
        let mut in_products = 0.0;
        for &id in full.iter().rev() {
            let k = self.occ[id.index()];
            before.add_scaled(&plain.ops(id), k);
            let occ = &mut self.occ;
            let is_mul = matches!(cas.node(id), Node::Mul(_));
            cas.each_child(id, |c| {
                occ[c.index()] += k;
                if is_mul && is_reciprocal(cas, c) {
                    in_products += k;
                }
            });
        }
        before.divs -= in_products;
        before
    }
}

/// Appends the decimal digits of `v` (the hot path of writing names).
fn push_u32(s: &mut String, mut v: u32) {
    let mut buf = [0u8; 10];
    let mut i = buf.len();
    loop {
        i -= 1;
        buf[i] = b'0' + (v % 10) as u8;
        v /= 10;
        if v == 0 {
            break;
        }
    }
    for &b in &buf[i..] {
        s.push(b as char);
    }
}

/// Binding strength of emitted expressions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum P {
    Sum = 1,
    Prod = 2,
    Unary = 3,
    Atom = 4,
}

/// A float literal as `proc_macro2` writes an unsuffixed one (`1.0`,
/// `0.25`), in exponent form where that is much shorter (`1e300`).
fn write_float(s: &mut String, v: f64) {
    let start = s.len();
    let _ = write!(s, "{v}");
    if s.len() - start > 24 {
        s.truncate(start);
        let _ = write!(s, "{v:e}");
    } else if !s[start..].contains('.') {
        s.push_str(".0");
    }
}

/// A number: its text and binding strength.
fn write_number(s: &mut String, v: f64) -> P {
    if v.is_nan() {
        s.push_str("f64::NAN");
        P::Atom
    } else if v.is_infinite() {
        s.push_str(if v > 0.0 {
            "f64::INFINITY"
        } else {
            "f64::NEG_INFINITY"
        });
        P::Atom
    } else if v < 0.0 {
        s.push('-');
        write_float(s, -v);
        P::Unary
    } else {
        write_float(s, v);
        P::Atom
    }
}

fn number_prec(v: f64) -> P {
    if v < 0.0 && v.is_finite() {
        P::Unary
    } else {
        P::Atom
    }
}

/// The magnitude of a signed term (see [`Writer::signed`]).
#[derive(Clone, Copy)]
enum Mag {
    /// A node written as it is.
    Node(Id),
    /// A positive number.
    Num(f64),
    /// The factors of a product without its sign.
    Product(Id),
}

/// What a body's roots are stored into.
enum Store<'a> {
    /// `prefix[k] = root;` per root; the prefixes are given.
    Lines(&'a [String]),
    /// The single root is the body's value (a tail expression).
    Tail,
}

/// Writes one straight-line body as text.
struct Writer<'a> {
    cas: &'a Cas,
    hoist: Hoist<'a>,
    sc: &'a mut Scratch,
    stamp: u32,
    indent: usize,
    out: String,
    /// A reusable line buffer.
    buf: String,
    /// Per line written: its operations, and whether the next line belongs
    /// to the same statement group (partial results of a split).
    meta: Vec<LineMeta>,
    next: LineMeta,
}

/// What is known of one written line.
#[derive(Debug, Clone, Copy, Default)]
struct LineMeta {
    cost: f64,
    cont: bool,
}

impl Writer<'_> {
    fn is_bound(&self, id: Id) -> bool {
        self.sc.bound[id.index()] == self.stamp
    }

    /// A name (a bound `let` or a precomputed value) or a leaf.
    fn is_atomic(&self, id: Id) -> bool {
        self.is_bound(id)
            || self.hoist.get(id).is_some()
            || matches!(self.cas.node(id), Node::Const(_) | Node::Sym(_))
    }

    fn write_name(&self, s: &mut String, id: Id) -> bool {
        if self.is_bound(id) {
            s.push('x');
            push_u32(s, id.0);
            true
        } else if let Some(k) = self.hoist.get(id) {
            s.push_str("c[");
            push_u32(s, k);
            s.push(']');
            true
        } else {
            false
        }
    }

    fn text(&self, id: Id) -> Option<&str> {
        (self.sc.has_text[id.index()] == self.stamp).then(|| self.sc.texts[id.index()].as_str())
    }

    /// Binding strength of `id` as [`Self::write_p`] writes it.
    fn prec(&self, id: Id) -> P {
        if self.is_bound(id) || self.hoist.get(id).is_some() {
            return P::Atom;
        }
        match self.cas.node(id) {
            Node::Const(b) => number_prec(f64::from_bits(*b)),
            Node::Sym(_) => P::Atom,
            Node::Add(_) => P::Sum,
            Node::Mul(_) => {
                let (neg, m) = self.signed(id);
                if neg {
                    P::Unary
                } else {
                    self.mag_prec(m)
                }
            }
            Node::Pow(_, e) => match self.cas.as_const(*e) {
                Some(ev) if ev < 0.0 => P::Prod,
                _ => P::Atom,
            },
            _ => P::Atom,
        }
    }

    /// Writes `id` with at least binding strength `min`.
    fn write(&self, s: &mut String, id: Id, min: P) {
        if self.prec(id) < min {
            s.push('(');
            self.write_p(s, id);
            s.push(')');
        } else {
            self.write_p(s, id);
        }
    }

    /// Writes `id` at its own binding strength.
    fn write_p(&self, s: &mut String, id: Id) {
        if self.write_name(s, id) {
            return;
        }
        if let Some(t) = self.text(id) {
            s.push_str(t);
            return;
        }
        let cas = self.cas;
        match cas.node(id) {
            Node::Const(b) => {
                write_number(s, f64::from_bits(*b));
            }
            Node::Sym(sym) => match cas.sym_kind(*sym) {
                SymKind::Param => {
                    s.push_str("p.");
                    s.push_str(cas.sym_name(*sym));
                }
                SymKind::Coord(i) => {
                    s.push_str("q[");
                    push_u32(s, i as u32);
                    s.push(']');
                }
                SymKind::Rate(i) => {
                    s.push_str("qd[");
                    push_u32(s, i as u32);
                    s.push(']');
                }
                SymKind::Time => s.push('t'),
                // Placeholders never reach emitted code; a NaN makes a
                // mistake visible instead of silently wrong.
                SymKind::Temp => s.push_str("f64::NAN"),
            },
            Node::Add(ts) => {
                for (k, &t) in ts.iter().enumerate() {
                    let (neg, m) = self.signed(t);
                    s.push_str(match (k, neg) {
                        (0, false) => "",
                        (0, true) => "-",
                        (_, false) => " + ",
                        (_, true) => " - ",
                    });
                    self.write_mag(s, m, P::Prod);
                }
            }
            Node::Mul(_) => {
                let (neg, m) = self.signed(id);
                if neg {
                    s.push('-');
                }
                self.write_mag(s, m, if neg { P::Unary } else { P::Sum });
            }
            Node::Pow(b, e) => match cas.as_const(*e) {
                Some(ev) if ev < 0.0 => {
                    s.push_str("1.0 / ");
                    self.power(s, *b, -ev);
                }
                Some(ev) => self.power(s, *b, ev),
                None => {
                    self.write(s, *b, P::Atom);
                    s.push_str(".powf(");
                    self.write(s, *e, P::Sum);
                    s.push(')');
                }
            },
            Node::Func(f, a) => {
                if *f == Func::Sign {
                    s.push_str("if ");
                    self.write(s, *a, P::Atom);
                    s.push_str(" > 0.0 { 1.0 } else if ");
                    self.write(s, *a, P::Atom);
                    s.push_str(" < 0.0 { -1.0 } else { 0.0 }");
                    return;
                }
                self.write(s, *a, P::Atom);
                s.push_str(match f {
                    Func::Sin => ".sin()",
                    Func::Cos => ".cos()",
                    Func::Tan => ".tan()",
                    Func::Asin => ".asin()",
                    Func::Acos => ".acos()",
                    Func::Atan => ".atan()",
                    Func::Exp => ".exp()",
                    Func::Ln => ".ln()",
                    Func::Abs => ".abs()",
                    Func::Sign => unreachable!("written above"),
                });
            }
            Node::Atan2(y, x) => self.method2(s, *y, "atan2", *x),
            Node::Min(a, b) => self.method2(s, *a, "min", *b),
            Node::Max(a, b) => self.method2(s, *a, "max", *b),
            Node::IfPos(c, a, b) => {
                s.push_str("if ");
                self.write(s, *c, P::Sum);
                s.push_str(" > 0.0 { ");
                self.write(s, *a, P::Sum);
                s.push_str(" } else { ");
                self.write(s, *b, P::Sum);
                s.push_str(" }");
            }
        }
    }

    fn method2(&self, s: &mut String, a: Id, name: &str, b: Id) {
        self.write(s, a, P::Atom);
        s.push('.');
        s.push_str(name);
        s.push('(');
        self.write(s, b, P::Sum);
        s.push(')');
    }

    /// `b ^ e` for a positive constant `e`, binding as an atom.
    fn power(&self, s: &mut String, b: Id, e: f64) {
        if e == 1.0 {
            self.write(s, b, P::Atom);
            return;
        }
        self.write(s, b, P::Atom);
        if e == 0.5 {
            s.push_str(".sqrt()");
        } else if e.fract() == 0.0 && e <= 64.0 {
            let _ = write!(s, ".powi({})", e as i32);
        } else {
            s.push_str(".powf(");
            write_float(s, e);
            s.push(')');
        }
    }

    /// Splits `id` into a sign and a magnitude, so that a sum can print
    /// `a - b * c` instead of `a + -b * c`.
    fn signed(&self, id: Id) -> (bool, Mag) {
        if self.is_bound(id) || self.hoist.get(id).is_some() {
            return (false, Mag::Node(id));
        }
        match self.cas.node(id) {
            Node::Const(b) if f64::from_bits(*b) < 0.0 => (true, Mag::Num(-f64::from_bits(*b))),
            Node::Mul(fs) => {
                let neg = fs.iter().any(|&f| {
                    !self.is_bound(f)
                        && self.hoist.get(f).is_none()
                        && self.cas.as_const(f).is_some_and(|v| v < 0.0)
                });
                (neg, Mag::Product(id))
            }
            _ => (false, Mag::Node(id)),
        }
    }

    /// A factor of a product as it is written: `Some((base, exponent))` for
    /// a denominator, else `None`; `skip` for a `-1` coefficient.
    fn factor_kind(&self, f: Id) -> Factor {
        if self.is_bound(f) || self.hoist.get(f).is_some() {
            return Factor::Num(f);
        }
        match self.cas.node(f) {
            Node::Const(b) if f64::from_bits(*b) == -1.0 => Factor::Skip,
            Node::Const(b) if f64::from_bits(*b) < 0.0 => Factor::Abs(-f64::from_bits(*b)),
            Node::Pow(b, e) => match self.cas.as_const(*e) {
                Some(ev) if ev < 0.0 => Factor::Den(*b, -ev),
                _ => Factor::Num(f),
            },
            _ => Factor::Num(f),
        }
    }

    fn mag_prec(&self, m: Mag) -> P {
        match m {
            Mag::Node(id) => self.prec(id),
            Mag::Num(_) => P::Atom,
            Mag::Product(id) => {
                let Node::Mul(fs) = self.cas.node(id) else {
                    return self.prec(id);
                };
                let mut num = 0;
                let mut den = 0;
                let mut only = None;
                for &f in fs.iter() {
                    match self.factor_kind(f) {
                        Factor::Skip => {}
                        Factor::Den(..) => den += 1,
                        Factor::Abs(_) => {
                            num += 1;
                            only = None;
                        }
                        Factor::Num(f) => {
                            num += 1;
                            only = Some(f);
                        }
                    }
                }
                match (num, den, only) {
                    (0, 0, _) => P::Atom,
                    (1, 0, Some(f)) => self.prec(f).max(P::Unary),
                    (1, 0, None) => P::Atom,
                    _ => P::Prod,
                }
            }
        }
    }

    fn write_mag(&self, s: &mut String, m: Mag, min: P) {
        let p = self.mag_prec(m);
        if p < min {
            s.push('(');
        }
        match m {
            Mag::Node(id) => self.write_p(s, id),
            Mag::Num(v) => write_float(s, v),
            Mag::Product(id) => self.write_product(s, id, None),
        }
        if p < min {
            s.push(')');
        }
    }

    /// The magnitude of a product; with `head`, the first `head.1` numerator
    /// factors are replaced by the name `head.0`.
    fn write_product(&self, s: &mut String, id: Id, head: Option<(&str, usize)>) {
        let Node::Mul(fs) = self.cas.node(id) else {
            self.write_p(s, id);
            return;
        };
        let mut first = true;
        let mut skip = 0;
        if let Some((name, k)) = head {
            s.push_str(name);
            first = false;
            skip = k;
        }
        let mut dens = 0;
        for &f in fs.iter() {
            let text = match self.factor_kind(f) {
                Factor::Skip => continue,
                Factor::Den(..) => {
                    dens += 1;
                    continue;
                }
                k => k,
            };
            if skip > 0 {
                skip -= 1;
                continue;
            }
            if !first {
                s.push_str(" * ");
            }
            first = false;
            match text {
                Factor::Abs(v) => write_float(s, v),
                Factor::Num(f) => self.write(s, f, P::Unary),
                Factor::Skip | Factor::Den(..) => {}
            }
        }
        if first {
            s.push_str("1.0");
        }
        if dens > 0 {
            s.push_str(" / ");
            if dens > 1 {
                s.push('(');
            }
            let mut k = 0;
            for &f in fs.iter() {
                if let Factor::Den(b, e) = self.factor_kind(f) {
                    if k > 0 {
                        s.push_str(" * ");
                    }
                    k += 1;
                    self.power(s, b, e);
                }
            }
            if dens > 1 {
                s.push(')');
            }
        }
    }

    /// The subexpressions written inline in `id`'s text, for binding when
    /// its line is too long.
    fn inline_parts(&self, id: Id) -> Vec<Id> {
        let mut parts = Vec::new();
        let cas = self.cas;
        let mut push = |c: Id| {
            if !self.is_atomic(c) {
                parts.push(c);
            }
        };
        match cas.node(id) {
            Node::Mul(fs) => {
                for &f in fs.iter() {
                    match self.factor_kind(f) {
                        Factor::Den(b, _) => push(b),
                        Factor::Num(f) => push(f),
                        _ => {}
                    }
                }
            }
            Node::Pow(b, e) => {
                if cas.as_const(*e).is_none() {
                    push(*e);
                }
                push(*b);
            }
            Node::Add(ts) => {
                for &t in ts.iter() {
                    push(t);
                }
            }
            _ => cas.each_child(id, &mut push),
        }
        parts
    }

    fn line(&mut self, text: &str) {
        for _ in 0..self.indent {
            self.out.push(' ');
        }
        self.out.push_str(text);
        self.out.push('\n');
        self.meta.push(std::mem::take(&mut self.next));
    }

    /// Operations of the inline text of `id` (0 for a name or leaf).
    fn cost(&self, id: Id) -> f64 {
        if self.is_atomic(id) {
            0.0
        } else {
            self.sc.icost[id.index()]
        }
    }

    /// Operations of the line that writes `id` now: its own and those of
    /// the subexpressions still written inline in it.
    fn line_cost(&self, id: Id) -> f64 {
        if self.is_atomic(id) {
            return 0.0;
        }
        let mut c = self.hoist.ops(id).total();
        self.cas.each_child(id, |k| c += self.cost(k));
        c
    }

    /// `let x<id> = ...;`, binding first what keeps the line too long.
    fn emit_let(&mut self, id: Id) {
        let mut text = std::mem::take(&mut self.buf);
        loop {
            text.clear();
            text.push_str("let x");
            push_u32(&mut text, id.0);
            text.push_str(" = ");
            let head = text.len();
            self.write(&mut text, id, P::Sum);
            text.push(';');
            if self.indent + text.len() <= LINE_WIDTH {
                break;
            }
            // The longest inline part gets its own name.
            let mut best: Option<(usize, Id)> = None;
            let mut tmp = String::new();
            for c in self.inline_parts(id) {
                let len = match self.text(c) {
                    Some(t) => t.len(),
                    None => {
                        tmp.clear();
                        self.write(&mut tmp, c, P::Sum);
                        tmp.len()
                    }
                };
                if best.is_none_or(|(l, _)| len > l) {
                    best = Some((len, c));
                }
            }
            match best {
                Some((_, c)) => {
                    self.emit_let(c);
                }
                None => {
                    self.emit_split(id, head);
                    self.sc.bound[id.index()] = self.stamp;
                    return;
                }
            }
        }
        self.next = LineMeta {
            cost: self.line_cost(id),
            cont: false,
        };
        self.line(&text);
        self.buf = text;
        self.sc.bound[id.index()] = self.stamp;
    }

    /// A sum or product of names too long for one line, as partial results
    /// `x<id>_<k>`.
    fn emit_split(&mut self, id: Id, head: usize) {
        let budget = LINE_WIDTH.saturating_sub(self.indent + head + 6);
        let mut items: Vec<String> = Vec::new();
        match self.cas.node(id) {
            Node::Add(ts) => {
                for (k, &t) in ts.iter().enumerate() {
                    let (neg, m) = self.signed(t);
                    let mut s = String::from(match (k, neg) {
                        (0, false) => "",
                        (0, true) => "-",
                        (_, false) => " + ",
                        (_, true) => " - ",
                    });
                    self.write_mag(&mut s, m, P::Prod);
                    items.push(s);
                }
            }
            Node::Mul(fs) => {
                for &f in fs.iter() {
                    let mut s = String::new();
                    match self.factor_kind(f) {
                        Factor::Abs(v) => write_float(&mut s, v),
                        Factor::Num(f) => self.write(&mut s, f, P::Unary),
                        Factor::Skip | Factor::Den(..) => continue,
                    }
                    if !items.is_empty() {
                        s.insert_str(0, " * ");
                    }
                    items.push(s);
                }
            }
            _ => {
                // Not splittable: one long line.
                let mut text = format!("let x{} = ", id.0);
                self.write(&mut text, id, P::Sum);
                text.push(';');
                self.next = LineMeta {
                    cost: self.line_cost(id),
                    cont: false,
                };
                self.line(&text);
                return;
            }
        }
        let is_mul = matches!(self.cas.node(id), Node::Mul(_));
        // Partial results over runs of items that fit.
        let mut part = 0;
        let mut cur = String::new();
        let mut taken = 0;
        let mut k = 0;
        while k < items.len() {
            if !cur.is_empty() && cur.len() + items[k].len() > budget {
                let name = format!("x{}_{}", id.0, part);
                self.next = LineMeta {
                    cost: 0.0,
                    cont: true,
                };
                self.line(&format!("let {name} = {cur};"));
                part += 1;
                cur = name;
                taken = k;
            }
            cur.push_str(&items[k]);
            k += 1;
        }
        let text = if is_mul {
            let (neg, _) = self.signed(id);
            let mut body = String::new();
            if part > 0 {
                let name = format!("x{}_{}", id.0, part - 1);
                self.write_product(&mut body, id, Some((&name, taken)));
            } else {
                self.write_product(&mut body, id, None);
            }
            if neg {
                format!("-({body})")
            } else {
                body
            }
        } else {
            cur
        };
        self.next = LineMeta {
            cost: self.line_cost(id),
            cont: false,
        };
        self.line(&format!("let x{} = {text};", id.0));
    }

    /// `prefix root;` (or the tail expression `root`), binding the root
    /// first if the line would be too long.
    fn emit_store(&mut self, prefix: &str, root: Id, tail: bool) {
        let mut text = String::from(prefix);
        self.write(&mut text, root, P::Sum);
        if !tail {
            text.push(';');
        }
        if self.indent + text.len() > LINE_WIDTH && !self.is_atomic(root) {
            self.emit_let(root);
            text.clear();
            text.push_str(prefix);
            self.write(&mut text, root, P::Sum);
            if !tail {
                text.push(';');
            }
        }
        self.next = LineMeta {
            cost: self.line_cost(root),
            cont: false,
        };
        self.line(&text);
    }
}

/// How a factor of a product is written.
#[derive(Clone, Copy)]
enum Factor {
    /// The `-1` coefficient: only a sign.
    Skip,
    /// A negative coefficient, written as its magnitude.
    Abs(f64),
    /// A numerator factor.
    Num(Id),
    /// A denominator `base ^ exponent` (exponent positive).
    Den(Id, f64),
}

/// A written body and its operation count after CSE.
struct Body {
    text: String,
    after: OpCounts,
    meta: Vec<LineMeta>,
}

/// Writes the body computing `roots` into their stores, at `indent`.
fn body(
    cas: &Cas,
    sc: &mut Scratch,
    hoist: Hoist<'_>,
    roots: &[Id],
    store: Store<'_>,
    indent: usize,
    prelude: &str,
) -> Body {
    let (stamp, order) = sc.collect(cas, roots, hoist);
    // Uses, and (in `occ`) whether a node is a factor of a product.
    for &id in &order {
        sc.occ[id.index()] = 0.0;
    }
    for &id in &order {
        if hoist.get(id).is_some() {
            continue;
        }
        let is_mul = matches!(cas.node(id), Node::Mul(_));
        let (uses, occ) = (&mut sc.uses, &mut sc.occ);
        cas.each_child(id, |c| {
            uses[c.index()] += 1;
            if is_mul {
                occ[c.index()] = 1.0;
            }
        });
    }
    for &r in roots {
        sc.uses[r.index()] += 1;
    }
    // Operations as written: a node used twice gets a name (a product
    // multiplies by it, reciprocal or not); a reciprocal used once in a
    // product is its denominator.
    let mut after = OpCounts::default();
    for &id in &order {
        if hoist.get(id).is_some() {
            continue;
        }
        let mut o = hoist.ops(id);
        match cas.node(id) {
            Node::Mul(fs) => {
                // Only a reciprocal changes how it is written when named.
                let named = |f: Id| {
                    hoist.get(f).is_some() || (is_reciprocal(cas, f) && sc.uses[f.index()] >= 2)
                };
                o = mul_ops(cas, fs, named);
            }
            _ if is_reciprocal(cas, id) && sc.uses[id.index()] < 2 && sc.occ[id.index()] > 0.0 => {
                o.divs -= 1.0;
            }
            _ => {}
        }
        after.add_scaled(&o, 1.0);
    }
    let mut w = Writer {
        cas,
        hoist,
        sc,
        stamp,
        indent,
        out: String::with_capacity(64 * (order.len() + roots.len())),
        buf: String::with_capacity(128),
        meta: Vec::new(),
        next: LineMeta::default(),
    };
    for line in prelude.lines() {
        w.line(line);
    }
    for &id in &order {
        if w.is_atomic(id) {
            continue;
        }
        let mut cost = hoist.ops(id).total();
        cas.each_child(id, |c| cost += w.cost(c));
        w.sc.icost[id.index()] = cost;
        let negation = matches!(cas.node(id), Node::Mul(fs) if fs.len() == 2
            && fs.iter().any(|&f| cas.is_const(f, -1.0))
            && fs.iter().all(|&f| matches!(cas.node(f), Node::Const(_) | Node::Sym(_))));
        if negation || w.sc.uses[id.index()] < 2 {
            // Written inline in its one use; a long one gets a name.
            let mut t = std::mem::take(&mut w.sc.texts[id.index()]);
            t.clear();
            w.write_p(&mut t, id);
            let long = t.len() > INLINE_MAX && !negation;
            w.sc.texts[id.index()] = t;
            w.sc.has_text[id.index()] = w.stamp;
            if long {
                w.emit_let(id);
            }
            continue;
        }
        w.emit_let(id);
    }
    match store {
        Store::Lines(prefixes) => {
            for (prefix, &r) in prefixes.iter().zip(roots) {
                w.emit_store(prefix, r, false);
            }
        }
        Store::Tail => {
            if let Some(&r) = roots.first() {
                w.emit_store("", r, true);
            }
        }
    }
    Body {
        text: w.out,
        after,
        meta: w.meta,
    }
}

/// The maximal subexpressions of `roots` that depend on parameters only
/// (and are not a bare parameter or constant): they are computed once per
/// parameter set, not at every evaluation. Numbered in id order; dense by
/// node index.
fn parameter_only(cas: &Cas, roots: &[Id]) -> (Vec<u32>, Vec<Id>) {
    let max = cas.len();
    // Bottom-up flag over the arena: ids are a topological order.
    let mut param_only = vec![false; max];
    for i in 0..max {
        let id = Id(i as u32);
        param_only[i] = match cas.node(id) {
            Node::Const(_) => true,
            Node::Sym(s) => cas.sym_kind(*s) == SymKind::Param,
            _ => {
                let mut all = true;
                cas.each_child(id, |c| all &= param_only[c.index()]);
                all
            }
        };
    }
    let mut found: Vec<Id> = Vec::new();
    let mut seen = vec![false; max];
    let mut stack: Vec<Id> = roots.to_vec();
    while let Some(n) = stack.pop() {
        if std::mem::replace(&mut seen[n.index()], true) {
            continue;
        }
        if matches!(cas.node(n), Node::Const(_) | Node::Sym(_)) {
            continue;
        }
        if param_only[n.index()] {
            found.push(n);
            continue;
        }
        cas.each_child(n, |c| stack.push(c));
    }
    found.sort_unstable();
    let mut slot = vec![NONE; max];
    for (k, id) in found.iter().enumerate() {
        slot[id.index()] = k as u32;
    }
    (slot, found)
}

/// Metadata of a parameter, for emission.
#[derive(Debug, Clone)]
pub struct ParamMeta {
    /// Identifier.
    pub name: String,
    /// Default value.
    pub default: f64,
    /// Unit.
    pub unit: String,
    /// Description.
    pub description: String,
}

/// Metadata of a coordinate.
#[derive(Debug, Clone)]
pub struct CoordMeta {
    /// Identifier.
    pub name: String,
    /// Unit.
    pub unit: String,
    /// Description.
    pub description: String,
    /// Sampling range.
    pub range: (f64, f64),
    /// Sampling range of the rate.
    pub rate_range: (f64, f64),
    /// Initial value (a guess for the equilibrium).
    pub initial: f64,
    /// Initial rate.
    pub rate_initial: f64,
}

/// Metadata of an output.
#[derive(Debug, Clone)]
pub struct OutputMeta {
    /// Identifier.
    pub name: String,
    /// Unit.
    pub unit: String,
    /// Description.
    pub description: String,
}

/// Crossing direction of an event.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EventDirection {
    /// Negative to positive.
    Rising,
    /// Positive to negative.
    Falling,
    /// Either.
    Either,
}

/// Metadata of an event.
#[derive(Debug, Clone)]
pub struct EventMeta {
    /// Identifier.
    pub name: String,
    /// Description.
    pub description: String,
    /// Crossing direction.
    pub direction: EventDirection,
    /// Phase watched in.
    pub from: Option<usize>,
    /// Phase entered.
    pub to: Option<usize>,
    /// Whether the run stops.
    pub terminal: bool,
}

/// One phase's equations.
#[derive(Debug, Clone)]
pub struct PhaseGen {
    /// Identifier.
    pub name: String,
    /// Description.
    pub description: String,
    /// Frozen coordinates.
    pub frozen: Vec<usize>,
    /// The derived equations.
    pub eq: crate::mechanics::Equations,
    /// Output expressions.
    pub outputs: Vec<Id>,
    /// Event expressions.
    pub events: Vec<Id>,
}

/// A model ready for emission.
#[derive(Debug, Clone)]
pub struct GenModel {
    /// Identifier (module name).
    pub name: String,
    /// Description.
    pub description: String,
    /// Where the spec came from, for the header.
    pub source: String,
    /// Parameters.
    pub params: Vec<ParamMeta>,
    /// Coordinates.
    pub coords: Vec<CoordMeta>,
    /// Outputs.
    pub outputs: Vec<OutputMeta>,
    /// Events.
    pub events: Vec<EventMeta>,
    /// Phases (at least one).
    pub phases: Vec<PhaseGen>,
}

/// Operation counts of one generated function.
#[derive(Debug, Clone, PartialEq)]
pub struct FunctionStats {
    /// Phase (`-` for `precompute`).
    pub phase: String,
    /// Function name.
    pub function: String,
    /// Operations written out as trees (no CSE, no precomputation).
    pub before: OpCounts,
    /// Operations the generated code performs (CSE within each piece).
    pub after: OpCounts,
    /// Pieces the function is split into (1: not split).
    pub pieces: usize,
    /// Values carried from one piece to later ones, at most at a time (the
    /// length of the array the pieces share; 0 when not split).
    pub slots: usize,
}

/// Operation counts of every generated function of a model, by phase.
#[derive(Debug, Clone, Default)]
pub struct Stats {
    /// One entry per function, in emission order.
    pub functions: Vec<FunctionStats>,
}

impl Stats {
    /// A table, one line per function.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{:<8} {:<22} {:>12} {:>12} {:>6} {:>6}   after CSE: add mul div call select (calls by function)",
            "phase", "function", "ops no CSE", "ops CSE", "pieces", "slots"
        );
        for fs in &self.functions {
            let a = &fs.after;
            let _ = writeln!(
                s,
                "{:<8} {:<22} {:>12} {:>12} {:>6} {:>6}   {} {} {} {} {} ({})",
                fs.phase,
                fs.function,
                fs.before.total(),
                a.total(),
                fs.pieces,
                fs.slots,
                a.adds,
                a.muls,
                a.divs,
                a.calls,
                a.selects,
                a.calls_text()
            );
        }
        s
    }
}

fn lit(s: &str) -> Literal {
    Literal::string(s)
}

/// A number as tokens (metadata: defaults, ranges).
fn f(v: f64) -> TokenStream {
    if v.is_nan() {
        quote!(f64::NAN)
    } else if v == f64::INFINITY {
        quote!(f64::INFINITY)
    } else if v == f64::NEG_INFINITY {
        quote!(f64::NEG_INFINITY)
    } else if v < 0.0 {
        let l = Literal::f64_unsuffixed(-v);
        quote!(-#l)
    } else {
        let l = Literal::f64_unsuffixed(v);
        quote!(#l)
    }
}

/// The function bodies written as text, each standing in the formatted
/// items as the statement `__body!(k);`.
struct Bodies {
    texts: Vec<String>,
    /// Piece functions of body `k`, standing in as the item `__pieces!(k);`.
    items: Vec<String>,
}

impl Bodies {
    /// Replaces each placeholder line of `formatted` by its body.
    fn splice(&self, formatted: &str, out: &mut String) {
        out.reserve(formatted.len() + self.texts.iter().map(String::len).sum::<usize>());
        'lines: for line in formatted.split_inclusive('\n') {
            let t = line.trim_start();
            for (prefix, texts) in [("__body!(", &self.texts), ("__pieces!(", &self.items)] {
                if let Some(k) = t
                    .strip_prefix(prefix)
                    .and_then(|r| r.strip_suffix(");\n"))
                    .and_then(|k| k.parse::<usize>().ok())
                {
                    out.push_str(&texts[k]);
                    continue 'lines;
                }
            }
            out.push_str(line);
        }
    }
}

/// One generated function of a phase, as numbers: its roots and where they
/// are stored (`None`: a scalar function returning its one root).
struct FnSpec {
    phase: usize,
    name: &'static str,
    roots: Vec<Id>,
    stores: Option<Vec<String>>,
}

/// A body cut into pieces: the body that calls them, the piece functions,
/// and the size of the array that carries values between them.
struct Split {
    calls: String,
    items: String,
    pieces: usize,
    slots: usize,
}

/// The names `x<id>` a line reads (not partial results `x<id>_<k>`, not
/// parameter fields), and the one it defines (`let x<id> = ...`).
fn line_names(line: &str) -> (Option<u32>, Vec<u32>) {
    let b = line.as_bytes();
    let t = line.trim_start();
    let def = t.strip_prefix("let x").and_then(|r| {
        let d = r.bytes().take_while(u8::is_ascii_digit).count();
        r[d..].starts_with(" = ").then(|| r[..d].parse().ok())?
    });
    let mut refs = Vec::new();
    let ident = |c: u8| c.is_ascii_alphanumeric() || c == b'_';
    let mut i = 0;
    let mut first = def.is_some();
    while i < b.len() {
        if b[i] == b'"' {
            // String literals hold no names (none occur in bodies).
            break;
        }
        if b[i] == b'x' && (i == 0 || !(ident(b[i - 1]) || b[i - 1] == b'.')) {
            let d = b[i + 1..].iter().take_while(|c| c.is_ascii_digit()).count();
            let end = i + 1 + d;
            if d > 0 && (end == b.len() || !ident(b[end])) {
                if first {
                    first = false;
                } else if let Ok(v) = line[i + 1..end].parse() {
                    refs.push(v);
                }
                i = end;
                continue;
            }
        }
        i += 1;
    }
    (def, refs)
}

/// A signature as prettyplease writes it: on one line if that fits the
/// margin, else one parameter per line.
fn signature(out: &mut String, indent: usize, head: &str, params: &[String], tail: &str) {
    let pad = " ".repeat(indent);
    let flat = format!("{pad}{head}({}){tail}", params.join(", "));
    if flat.len() <= 89 {
        out.push_str(&flat);
    } else {
        let _ = writeln!(out, "{pad}{head}(");
        for p in params {
            let _ = writeln!(out, "{pad}    {p},");
        }
        let _ = write!(out, "{pad}){tail}");
    }
    out.push('\n');
}

/// Cuts a body of more than `budget` operations into pieces of about
/// `budget` each, at statement boundaries, keeping CSE across them: a
/// value a later piece reads is stored in the array `w` where it is
/// computed and read back where it is needed (slots are reused once no
/// later piece reads them). `None` if the body fits in one piece.
fn split_body(
    b: &Body,
    budget: f64,
    name: &str,
    params: &[String],
    call_args: &str,
) -> Option<Split> {
    if b.meta.iter().map(|m| m.cost).sum::<f64>() <= budget {
        return None;
    }
    let lines: Vec<&str> = b.text.split_inclusive('\n').collect();
    if lines.len() != b.meta.len() {
        return None;
    }
    let mut segs: Vec<(usize, usize)> = Vec::new();
    let (mut start, mut run) = (0, 0.0);
    for (i, m) in b.meta.iter().enumerate() {
        run += m.cost;
        if !m.cont && run >= budget && i + 1 < lines.len() {
            segs.push((start, i + 1));
            start = i + 1;
            run = 0.0;
        }
    }
    segs.push((start, lines.len()));
    if segs.len() < 2 {
        return None;
    }
    // Where each name is defined, which earlier names each piece reads.
    let mut def_seg: std::collections::HashMap<u32, usize> = std::collections::HashMap::new();
    let mut defs: Vec<Vec<u32>> = vec![Vec::new(); segs.len()];
    let mut imports: Vec<Vec<u32>> = vec![Vec::new(); segs.len()];
    let mut last_use: std::collections::HashMap<u32, usize> = std::collections::HashMap::new();
    for (k, &(lo, hi)) in segs.iter().enumerate() {
        for line in &lines[lo..hi] {
            let (def, refs) = line_names(line);
            for r in refs {
                // Pieces are visited in order: a name last read in this
                // piece is already imported here.
                match def_seg.get(&r) {
                    Some(&d) if d < k && last_use.get(&r) != Some(&k) => {
                        imports[k].push(r);
                        last_use.insert(r, k);
                    }
                    _ => {}
                }
            }
            if let Some(d) = def {
                def_seg.insert(d, k);
                defs[k].push(d);
            }
        }
    }
    // Slots: a value occupies one from the end of its piece to the start of
    // the piece after its last reader.
    let mut slot: std::collections::HashMap<u32, usize> = std::collections::HashMap::new();
    let mut free: std::collections::BTreeSet<usize> = std::collections::BTreeSet::new();
    let mut expire: Vec<Vec<usize>> = vec![Vec::new(); segs.len() + 1];
    let mut slots = 0;
    let mut exports: Vec<Vec<(u32, usize)>> = vec![Vec::new(); segs.len()];
    for k in 0..segs.len() {
        for sl in std::mem::take(&mut expire[k]) {
            free.insert(sl);
        }
        for &d in &defs[k] {
            let Some(&l) = last_use.get(&d) else { continue };
            let sl = match free.pop_first() {
                Some(sl) => sl,
                None => {
                    slots += 1;
                    slots - 1
                }
            };
            slot.insert(d, sl);
            expire[l + 1].push(sl);
            exports[k].push((d, sl));
        }
    }
    let mut items = String::new();
    let mut calls = String::new();
    let _ = writeln!(calls, "        let mut w = [0.0; {slots}];");
    let mut all_params = params.to_vec();
    all_params.push(format!("w: &mut [f64; {slots}]"));
    for (k, &(lo, hi)) in segs.iter().enumerate() {
        items.push_str("    #[inline(never)]\n");
        signature(
            &mut items,
            4,
            &format!("fn {name}_part{k}"),
            &all_params,
            " {",
        );
        let mut imp = imports[k].clone();
        imp.sort_unstable();
        for r in imp {
            let _ = writeln!(items, "        let x{r} = w[{}];", slot[&r]);
        }
        for line in &lines[lo..hi] {
            items.push_str(line);
        }
        for &(d, sl) in &exports[k] {
            let _ = writeln!(items, "        w[{sl}] = x{d};");
        }
        items.push_str("    }\n");
        let _ = writeln!(
            calls,
            "        {name}_part{k}(p, c, t, q, {call_args}&mut w);"
        );
    }
    Some(Split {
        calls,
        items,
        pieces: segs.len(),
        slots,
    })
}

/// The generated functions of a phase, in emission order.
const PHASE_FNS: [&str; 13] = [
    "mass_matrix",
    "rhs",
    "mass_matrix_rhs",
    "potential_gradient",
    "potential_hessian",
    "rhs_jacobian_q",
    "rhs_jacobian_qd",
    "kinetic_energy",
    "potential_energy",
    "dissipation",
    "generalized_forces",
    "outputs",
    "events",
];

fn fn_specs(m: &GenModel) -> Vec<FnSpec> {
    let n = m.coords.len();
    let mat_stores = |target: &str| -> Vec<String> {
        (0..n * n)
            .map(|idx| format!("{target}[{}][{}] = ", idx / n, idx % n))
            .collect()
    };
    let vec_stores = |target: &str, len: usize| -> Vec<String> {
        (0..len).map(|i| format!("{target}[{i}] = ")).collect()
    };
    let flat = |mat: &Vec<Vec<Id>>| -> Vec<Id> { mat.iter().flatten().copied().collect() };
    let mut out = Vec::new();
    for (k, ph) in m.phases.iter().enumerate() {
        let eq = &ph.eq;
        for name in PHASE_FNS {
            let (roots, stores) = match name {
                "mass_matrix" => (flat(&eq.mass), Some(mat_stores("a"))),
                "rhs" => (eq.rhs.clone(), Some(vec_stores("s", n))),
                "mass_matrix_rhs" => {
                    let mut r = flat(&eq.mass);
                    r.extend(eq.rhs.iter().copied());
                    let mut st = mat_stores("a");
                    st.extend(vec_stores("s", n));
                    (r, Some(st))
                }
                "potential_gradient" => (eq.potential_gradient.clone(), Some(vec_stores("g", n))),
                "potential_hessian" => (flat(&eq.potential_hessian), Some(mat_stores("j"))),
                "rhs_jacobian_q" => (flat(&eq.rhs_jacobian_q), Some(mat_stores("j"))),
                "rhs_jacobian_qd" => (flat(&eq.rhs_jacobian_qd), Some(mat_stores("j"))),
                "kinetic_energy" => (vec![eq.kinetic], None),
                "potential_energy" => (vec![eq.potential], None),
                "dissipation" => (vec![eq.dissipation], None),
                "generalized_forces" => (eq.forces.clone(), Some(vec_stores("f", n))),
                "outputs" => (
                    ph.outputs.clone(),
                    Some(vec_stores("out", ph.outputs.len())),
                ),
                _ => (ph.events.clone(), Some(vec_stores("out", ph.events.len()))),
            };
            out.push(FnSpec {
                phase: k,
                name,
                roots,
                stores,
            });
        }
    }
    out
}

/// Parameters of the phase function `name` (as text), with `len` outputs,
/// and the arguments after `p, c, t, q` that a caller of its pieces passes.
/// A piece of `outputs` or `events` takes the fixed-size array the function
/// makes of its slice.
fn fn_params(
    name: &str,
    n: usize,
    n_pre: usize,
    len: usize,
    piece: bool,
) -> (Vec<String>, &'static str) {
    let mat = format!("&mut [[f64; {n}]; {n}]");
    let vec = format!("&mut [f64; {n}]");
    let qd = format!("qd: &[f64; {n}]");
    let out = if piece {
        format!("out: &mut [f64; {len}]")
    } else {
        "out: &mut [f64]".to_string()
    };
    let (rest, call): (Vec<String>, &str) = match name {
        "mass_matrix" => (vec![format!("a: {mat}")], "a, "),
        "rhs" => (vec![qd, format!("s: {vec}")], "qd, s, "),
        "mass_matrix_rhs" => (
            vec![qd, format!("a: {mat}"), format!("s: {vec}")],
            "qd, a, s, ",
        ),
        "potential_gradient" => (vec![format!("g: {vec}")], "g, "),
        "potential_hessian" => (vec![format!("j: {mat}")], "j, "),
        "rhs_jacobian_q" | "rhs_jacobian_qd" => (vec![qd, format!("j: {mat}")], "qd, j, "),
        "kinetic_energy" | "dissipation" => (vec![qd], "qd, "),
        "potential_energy" => (vec![], ""),
        "generalized_forces" => (vec![qd, format!("f: {vec}")], "qd, f, "),
        _ => (vec![qd, out], "qd, out, "),
    };
    let mut params = vec![
        "p: &Params".to_string(),
        format!("c: &[f64; {n_pre}]"),
        "t: f64".to_string(),
        format!("q: &[f64; {n}]"),
    ];
    params.extend(rest);
    (params, call)
}

/// Emits the module of one model with the default options; returns the
/// formatted source and the operation counts.
pub fn emit_model(cas: &Cas, m: &GenModel) -> (String, Stats) {
    emit_model_with(cas, m, &EmitOptions::default())
}

/// Emits the module of one model; returns the formatted source and the
/// operation counts.
///
/// The bodies are independent of each other and of the items around them,
/// so they are written in parallel (rayon), while the items are formatted;
/// the output does not depend on the number of threads.
pub fn emit_model_with(cas: &Cas, m: &GenModel, opts: &EmitOptions) -> (String, Stats) {
    use rayon::prelude::*;

    // Subexpressions of parameters only, over every function of every phase.
    let mut all_roots: Vec<Id> = Vec::new();
    for ph in &m.phases {
        let eq = &ph.eq;
        for mat in [
            &eq.mass,
            &eq.potential_hessian,
            &eq.rhs_jacobian_q,
            &eq.rhs_jacobian_qd,
        ] {
            all_roots.extend(mat.iter().flatten().copied());
        }
        for v in [
            &eq.rhs,
            &eq.potential_gradient,
            &eq.forces,
            &ph.outputs,
            &ph.events,
        ] {
            all_roots.extend(v.iter().copied());
        }
        all_roots.extend([eq.kinetic, eq.potential, eq.dissipation]);
    }
    let (slots, hoisted) = parameter_only(cas, &all_roots);
    let (plain_ops, hoist_ops) = rayon::join(|| ops_table(cas, &[]), || ops_table(cas, &slots));
    let hoist = Hoist {
        slots: &slots,
        ops: &hoist_ops,
    };
    let plain = Hoist {
        slots: &[],
        ops: &plain_ops,
    };
    let n_pre = hoisted.len();
    let pre_stores: Vec<String> = (0..n_pre).map(|k| format!("pre[{k}] = ")).collect();
    let specs = fn_specs(m);

    // One body per function; body 0 is `precompute`, body k + 1 the
    // function `specs[k]`.
    struct Job<'a> {
        roots: &'a [Id],
        stores: Option<&'a [String]>,
        hoisted: bool,
        prelude: String,
        tail: &'static str,
        indent: usize,
        /// Name, piece parameters and call arguments, if it may be split.
        split: Option<(&'static str, Vec<String>, String)>,
    }
    let mut jobs = vec![Job {
        roots: &hoisted,
        stores: Some(&pre_stores),
        hoisted: false,
        prelude: format!("let mut pre = [0.0; {n_pre}];"),
        tail: "pre",
        indent: 4,
        split: None,
    }];
    let n = m.coords.len();
    for spec in &specs {
        let split = spec.stores.as_ref().map(|_| {
            let (params, call) = fn_params(spec.name, n, n_pre, spec.roots.len(), true);
            (spec.name, params, call.to_string())
        });
        jobs.push(Job {
            roots: &spec.roots,
            stores: spec.stores.as_deref(),
            hoisted: true,
            prelude: String::new(),
            tail: "",
            indent: 8,
            split,
        });
    }

    let budget = opts.piece_ops as f64;
    let (written, formatted) = rayon::join(
        || {
            jobs.par_iter()
                .map(|job| {
                    let (before, mut b) = with_scratch(cas.len(), |sc| {
                        let store = match job.stores {
                            Some(p) => Store::Lines(p),
                            None => Store::Tail,
                        };
                        let h = if job.hoisted { hoist } else { plain };
                        let before = sc.tree_ops(cas, job.roots, plain);
                        (
                            before,
                            body(cas, sc, h, job.roots, store, job.indent, &job.prelude),
                        )
                    });
                    if !job.tail.is_empty() {
                        for _ in 0..job.indent {
                            b.text.push(' ');
                        }
                        b.text.push_str(job.tail);
                        b.text.push('\n');
                    }
                    let split = job.split.as_ref().and_then(|(name, params, call)| {
                        split_body(&b, budget, name, params, call)
                    });
                    (before, b, split)
                })
                .collect::<Vec<(OpCounts, Body, Option<Split>)>>()
        },
        || match fast_scaffold(m, n_pre, &specs) {
            Some(text) => Ok(text),
            None => scaffold(m, n_pre, &specs),
        },
    );

    let mut stats = Stats::default();
    let mut bodies = Bodies {
        texts: Vec::with_capacity(written.len()),
        items: Vec::with_capacity(written.len()),
    };
    for (k, (before, b, split)) in written.into_iter().enumerate() {
        let (phase, function) = match k {
            0 => ("-".to_string(), "precompute".to_string()),
            _ => (
                m.phases[specs[k - 1].phase].name.clone(),
                specs[k - 1].name.to_string(),
            ),
        };
        let (pieces, slots) = split.as_ref().map_or((1, 0), |s| (s.pieces, s.slots));
        stats.functions.push(FunctionStats {
            phase,
            function,
            before,
            after: b.after,
            pieces,
            slots,
        });
        match split {
            Some(s) => {
                bodies.texts.push(s.calls);
                bodies.items.push(s.items);
            }
            None => {
                bodies.texts.push(b.text);
                bodies.items.push(String::new());
            }
        }
    }
    let formatted = match formatted {
        Ok(f) => f,
        Err(msg) => return (format!("compile_error!({msg:?});\n"), stats),
    };
    let mut out = String::new();
    let _ = writeln!(
        out,
        "// @generated by codegen from {}. Do not edit.",
        m.source
    );
    let _ = writeln!(out, "//");
    let _ = writeln!(
        out,
        "// Model `{}`: {} coordinates, {} phases.",
        m.name,
        n,
        m.phases.len()
    );
    let _ = writeln!(
        out,
        "// Operation counts per function (without CSE / with CSE), pieces and the values they share:"
    );
    for line in stats.table().lines() {
        let _ = writeln!(out, "//   {line}");
    }
    out.push('\n');
    bodies.splice(&formatted, &mut out);
    (out, stats)
}

/// The items around the bodies, formatted, with the placeholder
/// `__body!(k);` for body `k`.
fn scaffold(m: &GenModel, n_pre: usize, specs: &[FnSpec]) -> Result<String, String> {
    let n = m.coords.len();
    let nl = Literal::usize_unsuffixed(n);
    let n_out = Literal::usize_unsuffixed(m.outputs.len());
    let n_ev = Literal::usize_unsuffixed(m.events.len());

    // Params.
    let fields: Vec<_> = m
        .params
        .iter()
        .map(|p| format_ident!("{}", p.name))
        .collect();
    let docs: Vec<String> = m
        .params
        .iter()
        .map(|p| {
            if p.unit.is_empty() {
                p.description.clone()
            } else {
                format!("{} [{}]", p.description, p.unit)
            }
        })
        .collect();
    let defaults: Vec<TokenStream> = m.params.iter().map(|p| f(p.default)).collect();
    let names: Vec<Literal> = m.params.iter().map(|p| lit(&p.name)).collect();
    let param_infos: Vec<TokenStream> = m
        .params
        .iter()
        .map(|p| {
            let (nm, u, d, v) = (
                lit(&p.name),
                lit(&p.unit),
                lit(&p.description),
                f(p.default),
            );
            quote!(::launcher_core::ParamInfo { name: #nm, default: #v, unit: #u, description: #d })
        })
        .collect();
    let coord_infos: Vec<TokenStream> = m
        .coords
        .iter()
        .map(|c| {
            let (nm, u, d) = (lit(&c.name), lit(&c.unit), lit(&c.description));
            let (a, b) = (f(c.range.0), f(c.range.1));
            let (ra, rb) = (f(c.rate_range.0), f(c.rate_range.1));
            quote!(::launcher_core::CoordInfo { name: #nm, unit: #u, description: #d, range: (#a, #b), rate_range: (#ra, #rb) })
        })
        .collect();
    let output_infos: Vec<TokenStream> = m
        .outputs
        .iter()
        .map(|o| {
            let (nm, u, d) = (lit(&o.name), lit(&o.unit), lit(&o.description));
            quote!(::launcher_core::OutputInfo { name: #nm, unit: #u, description: #d })
        })
        .collect();
    let opt = |v: Option<usize>| match v {
        Some(k) => {
            let k = Literal::usize_unsuffixed(k);
            quote!(Some(#k))
        }
        None => quote!(None),
    };
    let event_infos: Vec<TokenStream> = m
        .events
        .iter()
        .map(|e| {
            let (nm, d) = (lit(&e.name), lit(&e.description));
            let dir = match e.direction {
                EventDirection::Rising => quote!(::launcher_core::Direction::Rising),
                EventDirection::Falling => quote!(::launcher_core::Direction::Falling),
                EventDirection::Either => quote!(::launcher_core::Direction::Either),
            };
            let (from, to, term) = (opt(e.from), opt(e.to), e.terminal);
            quote!(::launcher_core::EventInfo { name: #nm, description: #d, direction: #dir, from_phase: #from, to_phase: #to, terminal: #term })
        })
        .collect();
    let phase_infos: Vec<TokenStream> = m
        .phases
        .iter()
        .map(|p| {
            let (nm, d) = (lit(&p.name), lit(&p.description));
            let fr = p.frozen.iter().map(|&k| Literal::usize_unsuffixed(k));
            quote!(::launcher_core::PhaseInfo { name: #nm, description: #d, frozen: &[#(#fr),*] })
        })
        .collect();
    let initial: Vec<TokenStream> = m.coords.iter().map(|c| f(c.initial)).collect();
    let rate_initial: Vec<TokenStream> = m.coords.iter().map(|c| f(c.rate_initial)).collect();

    let n_pre_v = n_pre;
    let n_pre = Literal::usize_unsuffixed(n_pre);
    let placeholder = |k: usize| {
        let k = Literal::usize_unsuffixed(k);
        quote!(__body!(#k);)
    };
    let pre_ph = placeholder(0);
    let pre_fn = quote! {
        /// Subexpressions of the parameters alone, computed once per
        /// parameter set instead of at every evaluation.
        #[allow(unused_mut)]
        pub fn precompute(p: &Params) -> [f64; #n_pre] {
            #pre_ph
        }
    };

    // Phase modules.
    let mut phase_mods = Vec::new();
    for (k, _) in m.phases.iter().enumerate() {
        let modname = format_ident!("phase{}", k);
        let mut fns = Vec::new();
        for (idx, spec) in specs.iter().enumerate().filter(|(_, s)| s.phase == k) {
            let len = Literal::usize_unsuffixed(spec.roots.len());
            // The parameters after `p, c, t, q`, from the one list of them.
            let (params, _) = fn_params(spec.name, n, n_pre_v, spec.roots.len(), false);
            let args: TokenStream = params[4..]
                .join(", ")
                .parse()
                .map_err(|e| format!("internal error: parameters do not lex: {e}"))?;
            let inline = matches!(spec.name, "mass_matrix" | "rhs" | "mass_matrix_rhs");
            let outputs = matches!(spec.name, "outputs" | "events");
            let prelude = outputs
                .then(|| quote!(let Some(out) = out.first_chunk_mut::<#len>() else { return };));
            let ret = spec.stores.is_none().then(|| quote!(-> f64));
            let inline = inline.then(|| quote!(#[inline]));
            let fi = format_ident!("{}", spec.name);
            // Body idx + 1; its pieces, if it is split, go before it.
            let ph = placeholder(idx + 1);
            let pieces = Literal::usize_unsuffixed(idx + 1);
            fns.push(quote! {
                __pieces!(#pieces);
                #inline
                pub fn #fi(p: &Params, c: &[f64; #n_pre], t: f64, q: &[f64; #nl], #args) #ret {
                    #prelude
                    #ph
                }
            });
        }
        phase_mods.push(quote! {
            /// Equations of one phase.
            pub mod #modname {
                use super::Params;
                #(#fns)*
            }
        });
    }

    let nph = m.phases.len();
    let dispatch = |call: TokenStream| -> TokenStream {
        let arms = (0..nph).map(|k| {
            let md = format_ident!("phase{}", k);
            let kk = Literal::usize_unsuffixed(k);
            if k + 1 == nph {
                quote!(_ => #md::#call)
            } else {
                quote!(#kk => #md::#call)
            }
        });
        quote!(match self.phase { #(#arms,)* })
    };
    let d_mass = dispatch(quote!(mass_matrix(&self.params, &self.pre, t, q, a)));
    let d_rhs = dispatch(quote!(rhs(&self.params, &self.pre, t, q, qd, s)));
    let d_as = dispatch(quote!(mass_matrix_rhs(
        &self.params,
        &self.pre,
        t,
        q,
        qd,
        a,
        s
    )));
    let d_grad = dispatch(quote!(potential_gradient(&self.params, &self.pre, t, q, g)));
    let d_hess = dispatch(quote!(potential_hessian(&self.params, &self.pre, t, q, h)));
    let d_jq = dispatch(quote!(rhs_jacobian_q(&self.params, &self.pre, t, q, qd, j)));
    let d_jqd = dispatch(quote!(rhs_jacobian_qd(
        &self.params,
        &self.pre,
        t,
        q,
        qd,
        j
    )));
    let d_t = dispatch(quote!(kinetic_energy(&self.params, &self.pre, t, q, qd)));
    let d_v = dispatch(quote!(potential_energy(&self.params, &self.pre, t, q)));
    let d_r = dispatch(quote!(dissipation(&self.params, &self.pre, t, q, qd)));
    let d_f = dispatch(quote!(generalized_forces(
        &self.params,
        &self.pre,
        t,
        q,
        qd,
        f
    )));
    let d_o = dispatch(quote!(outputs(&self.params, &self.pre, t, q, qd, out)));
    let d_e = dispatch(quote!(events(&self.params, &self.pre, t, q, qd, out)));
    let (mname, mdesc) = (lit(&m.name), lit(&m.description));

    let nparams = Literal::usize_unsuffixed(m.params.len());

    let code = quote! {
        /// Number of generalized coordinates.
        pub const N: usize = #nl;
        /// Number of outputs.
        pub const N_OUTPUTS: usize = #n_out;
        /// Number of events.
        pub const N_EVENTS: usize = #n_ev;

        /// The model's parameters: runtime values, so a sweep needs no rebuild.
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub struct Params {
            #(#[doc = #docs] pub #fields: f64,)*
        }

        impl Default for Params {
            fn default() -> Self {
                Self { #(#fields: #defaults,)* }
            }
        }

        impl Params {
            /// Parameter names, in spec order.
            pub const NAMES: [&'static str; #nparams] = [#(#names),*];

            /// Value of the parameter `name`.
            pub fn get(&self, name: &str) -> Option<f64> {
                match name {
                    #(#names => Some(self.#fields),)*
                    _ => None,
                }
            }

            /// Sets the parameter `name`; unknown names are rejected.
            pub fn set(&mut self, name: &str, value: f64) -> Result<(), ::launcher_core::UnknownParameter> {
                match name {
                    #(#names => self.#fields = value,)*
                    _ => {
                        return Err(::launcher_core::UnknownParameter {
                            name: name.to_string(),
                            known: Self::NAMES.join(", "),
                        })
                    }
                }
                Ok(())
            }
        }

        /// Static description of the model.
        pub static INFO: ::launcher_core::ModelInfo = ::launcher_core::ModelInfo {
            name: #mname,
            description: #mdesc,
            params: &[#(#param_infos),*],
            coordinates: &[#(#coord_infos),*],
            outputs: &[#(#output_infos),*],
            events: &[#(#event_infos),*],
            phases: &[#(#phase_infos),*],
        };

        /// Initial guess of the coordinates, from the spec.
        pub const INITIAL_Q: [f64; #nl] = [#(#initial),*];
        /// Initial rates, from the spec.
        pub const INITIAL_QD: [f64; #nl] = [#(#rate_initial),*];

        #pre_fn

        /// The model: parameters, the values precomputed from them, and the
        /// current phase. The parameters are private so that the
        /// precomputed values can never be stale: change them with
        /// `set_param` or `set_params`.
        #[derive(Debug, Clone, PartialEq)]
        pub struct Model {
            params: Params,
            pre: [f64; #n_pre],
            /// Index of the current phase in `INFO.phases`.
            pub phase: usize,
        }

        impl Default for Model {
            fn default() -> Self {
                Self::with_params(Params::default())
            }
        }

        impl Model {
            /// The model with default parameters, in its first phase.
            pub fn new() -> Self {
                Self::default()
            }

            /// The model with the given parameters, in its first phase.
            pub fn with_params(params: Params) -> Self {
                Self { pre: precompute(&params), params, phase: 0 }
            }

            /// The current parameters.
            pub fn params(&self) -> &Params {
                &self.params
            }

            /// Replaces all parameters.
            pub fn set_params(&mut self, params: Params) {
                self.pre = precompute(&params);
                self.params = params;
            }
        }

        #(#phase_mods)*

        impl ::launcher_core::Model<#nl> for Model {
            fn info(&self) -> &'static ::launcher_core::ModelInfo { &INFO }
            fn param(&self, name: &str) -> Option<f64> { self.params.get(name) }
            fn set_param(&mut self, name: &str, value: f64) -> Result<(), ::launcher_core::UnknownParameter> {
                self.params.set(name, value)?;
                self.pre = precompute(&self.params);
                Ok(())
            }
            fn initial_state(&self) -> ([f64; #nl], [f64; #nl]) { (INITIAL_Q, INITIAL_QD) }
            fn phase(&self) -> usize { self.phase }
            fn set_phase(&mut self, phase: usize) { self.phase = phase; }
            #[inline]
            fn mass_matrix(&self, t: f64, q: &[f64; #nl], a: &mut [[f64; #nl]; #nl]) { #d_mass }
            #[inline]
            fn rhs(&self, t: f64, q: &[f64; #nl], qd: &[f64; #nl], s: &mut [f64; #nl]) { #d_rhs }
            #[inline]
            fn mass_matrix_rhs(&self, t: f64, q: &[f64; #nl], qd: &[f64; #nl], a: &mut [[f64; #nl]; #nl], s: &mut [f64; #nl]) { #d_as }
            fn potential_gradient(&self, t: f64, q: &[f64; #nl], g: &mut [f64; #nl]) { #d_grad }
            fn potential_hessian(&self, t: f64, q: &[f64; #nl], h: &mut [[f64; #nl]; #nl]) { #d_hess }
            fn rhs_jacobian_q(&self, t: f64, q: &[f64; #nl], qd: &[f64; #nl], j: &mut [[f64; #nl]; #nl]) { #d_jq }
            fn rhs_jacobian_qd(&self, t: f64, q: &[f64; #nl], qd: &[f64; #nl], j: &mut [[f64; #nl]; #nl]) { #d_jqd }
            fn kinetic_energy(&self, t: f64, q: &[f64; #nl], qd: &[f64; #nl]) -> f64 { #d_t }
            fn potential_energy(&self, t: f64, q: &[f64; #nl]) -> f64 { #d_v }
            fn dissipation(&self, t: f64, q: &[f64; #nl], qd: &[f64; #nl]) -> f64 { #d_r }
            fn generalized_forces(&self, t: f64, q: &[f64; #nl], qd: &[f64; #nl], f: &mut [f64; #nl]) { #d_f }
            fn outputs(&self, t: f64, q: &[f64; #nl], qd: &[f64; #nl], out: &mut [f64]) { #d_o }
            fn events(&self, t: f64, q: &[f64; #nl], qd: &[f64; #nl], out: &mut [f64]) { #d_e }
        }
    };
    // The emitter builds the tokens itself, so a parse failure is a bug in
    // this module; it is reported as a compile error in the output.
    let file: syn::File = syn::parse2(code)
        .map_err(|e| format!("internal error: generated code does not parse: {e}"))?;
    Ok(prettyplease::unparse(&file))
}

/// The items of [`scaffold`], written directly as the text prettyplease
/// makes of them, without building and formatting a syntax tree. The
/// layout of these items depends on the model only through the lengths
/// of lists and lines, decided here by prettyplease's rules: a signature,
/// array or match arm stays on one line if it fits the 89-column margin,
/// a struct literal if it is also at most 35 columns wide (every
/// description struct is wider, so always broken). Where a line could need
/// a rule not written here (a line over the margin, a doc string that is
/// not one plain line), `None`: the caller formats with prettyplease
/// instead. Tests compare both on every shipped spec and on edge cases.
fn fast_scaffold(m: &GenModel, n_pre: usize, specs: &[FnSpec]) -> Option<String> {
    let n = m.coords.len();
    let mut o = String::with_capacity(64 * 1024);
    let s = |v: &str| Literal::string(v).to_string();
    let num = |v: f64| {
        if v.is_nan() {
            "f64::NAN".to_string()
        } else if v == f64::INFINITY {
            "f64::INFINITY".to_string()
        } else if v == f64::NEG_INFINITY {
            "f64::NEG_INFINITY".to_string()
        } else if v < 0.0 {
            format!("-{}", Literal::f64_unsuffixed(-v))
        } else {
            Literal::f64_unsuffixed(v).to_string()
        }
    };
    let fits = |line: &str| line.len() <= 89;
    // A line that must fit, or the fast path gives up.
    macro_rules! line {
        ($($arg:tt)*) => {{
            let l = format!($($arg)*);
            if !fits(&l) {
                return None;
            }
            o.push_str(&l);
            o.push('\n');
        }};
    }
    // An array `head[...]tail` on one line or one element per line.
    let array = |o: &mut String, indent: usize, head: &str, elems: &[String], tail: &str| -> bool {
        let pad = " ".repeat(indent);
        let flat = format!("{pad}{head}[{}]{tail}", elems.join(", "));
        if fits(&flat) {
            o.push_str(&flat);
            o.push('\n');
            return true;
        }
        let _ = writeln!(o, "{pad}{head}[");
        for e in elems {
            let l = format!("{pad}    {e},");
            if !fits(&l) {
                return false;
            }
            o.push_str(&l);
            o.push('\n');
        }
        let _ = writeln!(o, "{pad}]{tail}");
        true
    };
    let doc_ok = |d: &str| {
        !d.is_empty()
            && !d.starts_with('/')
            && !d.starts_with('!')
            && !d.chars().any(char::is_control)
    };

    line!("/// Number of generalized coordinates.");
    line!("pub const N: usize = {n};");
    line!("/// Number of outputs.");
    line!("pub const N_OUTPUTS: usize = {};", m.outputs.len());
    line!("/// Number of events.");
    line!("pub const N_EVENTS: usize = {};", m.events.len());
    line!("/// The model's parameters: runtime values, so a sweep needs no rebuild.");
    line!("#[derive(Debug, Clone, Copy, PartialEq)]");
    if m.params.is_empty() {
        line!("pub struct Params {{}}");
    } else {
        line!("pub struct Params {{");
        for p in &m.params {
            let doc = if p.unit.is_empty() {
                p.description.clone()
            } else {
                format!("{} [{}]", p.description, p.unit)
            };
            if !doc_ok(&doc) {
                return None;
            }
            // A doc line is a comment: it may exceed the margin.
            let _ = writeln!(o, "    ///{doc}");
            line!("    pub {}: f64,", p.name);
        }
        line!("}}");
    }
    line!("impl Default for Params {{");
    line!("    fn default() -> Self {{");
    let fields: Vec<String> = m
        .params
        .iter()
        .map(|p| format!("{}: {}", p.name, num(p.default)))
        .collect();
    let flat = if fields.is_empty() {
        "Self {}".to_string()
    } else {
        format!("Self {{ {} }}", fields.join(", "))
    };
    if flat.len() <= 35 {
        line!("        {flat}");
    } else {
        line!("        Self {{");
        for fl in &fields {
            line!("            {fl},");
        }
        line!("        }}");
    }
    line!("    }}");
    line!("}}");
    line!("impl Params {{");
    line!("    /// Parameter names, in spec order.");
    let names: Vec<String> = m.params.iter().map(|p| s(&p.name)).collect();
    if !array(
        &mut o,
        4,
        &format!("pub const NAMES: [&'static str; {}] = ", names.len()),
        &names,
        ";",
    ) {
        return None;
    }
    line!("    /// Value of the parameter `name`.");
    line!("    pub fn get(&self, name: &str) -> Option<f64> {{");
    line!("        match name {{");
    for (p, nm) in m.params.iter().zip(&names) {
        line!("            {nm} => Some(self.{}),", p.name);
    }
    line!("            _ => None,");
    line!("        }}");
    line!("    }}");
    line!("    /// Sets the parameter `name`; unknown names are rejected.");
    line!("    pub fn set(");
    line!("        &mut self,");
    line!("        name: &str,");
    line!("        value: f64,");
    line!("    ) -> Result<(), ::launcher_core::UnknownParameter> {{");
    line!("        match name {{");
    for (p, nm) in m.params.iter().zip(&names) {
        line!("            {nm} => self.{} = value,", p.name);
    }
    line!("            _ => {{");
    line!("                return Err(::launcher_core::UnknownParameter {{");
    line!("                    name: name.to_string(),");
    line!("                    known: Self::NAMES.join(\", \"),");
    line!("                }});");
    line!("            }}");
    line!("        }}");
    line!("        Ok(())");
    line!("    }}");
    line!("}}");

    // The static description: every struct literal in it is broken.
    line!("/// Static description of the model.");
    line!("pub static INFO: ::launcher_core::ModelInfo = ::launcher_core::ModelInfo {{");
    let _ = writeln!(o, "    name: {},", s(&m.name));
    let _ = writeln!(o, "    description: {},", s(&m.description));
    let list = |o: &mut String, field: &str, items: Vec<(&str, Vec<String>)>| {
        if items.is_empty() {
            let _ = writeln!(o, "    {field}: &[],");
            return;
        }
        let _ = writeln!(o, "    {field}: &[");
        for (ty, fields) in items {
            let _ = writeln!(o, "        ::launcher_core::{ty} {{");
            for fl in fields {
                let _ = writeln!(o, "            {fl},");
            }
            o.push_str("        },\n");
        }
        o.push_str("    ],\n");
    };
    let mut long = false;
    let mut check = |fl: String| {
        // Fields holding a string cannot break; others must fit.
        if !fl.contains('"') && fl.len() + 13 > 89 {
            long = true;
        }
        fl
    };
    let params = m
        .params
        .iter()
        .map(|p| {
            let fields = vec![
                format!("name: {}", s(&p.name)),
                check(format!("default: {}", num(p.default))),
                format!("unit: {}", s(&p.unit)),
                format!("description: {}", s(&p.description)),
            ];
            ("ParamInfo", fields)
        })
        .collect();
    let coords = m
        .coords
        .iter()
        .map(|c| {
            let fields = vec![
                format!("name: {}", s(&c.name)),
                format!("unit: {}", s(&c.unit)),
                format!("description: {}", s(&c.description)),
                check(format!("range: ({}, {})", num(c.range.0), num(c.range.1))),
                check(format!(
                    "rate_range: ({}, {})",
                    num(c.rate_range.0),
                    num(c.rate_range.1)
                )),
            ];
            ("CoordInfo", fields)
        })
        .collect();
    let outputs = m
        .outputs
        .iter()
        .map(|x| {
            let fields = vec![
                format!("name: {}", s(&x.name)),
                format!("unit: {}", s(&x.unit)),
                format!("description: {}", s(&x.description)),
            ];
            ("OutputInfo", fields)
        })
        .collect();
    let opt = |v: Option<usize>| v.map_or("None".to_string(), |k| format!("Some({k})"));
    let events = m
        .events
        .iter()
        .map(|e| {
            let dir = match e.direction {
                EventDirection::Rising => "Rising",
                EventDirection::Falling => "Falling",
                EventDirection::Either => "Either",
            };
            let fields = vec![
                format!("name: {}", s(&e.name)),
                format!("description: {}", s(&e.description)),
                format!("direction: ::launcher_core::Direction::{dir}"),
                format!("from_phase: {}", opt(e.from)),
                format!("to_phase: {}", opt(e.to)),
                format!("terminal: {}", e.terminal),
            ];
            ("EventInfo", fields)
        })
        .collect();
    let phases = m
        .phases
        .iter()
        .map(|p| {
            let fr: Vec<String> = p.frozen.iter().map(|k| k.to_string()).collect();
            let fields = vec![
                format!("name: {}", s(&p.name)),
                format!("description: {}", s(&p.description)),
                check(format!("frozen: &[{}]", fr.join(", "))),
            ];
            ("PhaseInfo", fields)
        })
        .collect();
    list(&mut o, "params", params);
    list(&mut o, "coordinates", coords);
    list(&mut o, "outputs", outputs);
    list(&mut o, "events", events);
    list(&mut o, "phases", phases);
    if long {
        return None;
    }
    line!("}};");
    line!("/// Initial guess of the coordinates, from the spec.");
    let init: Vec<String> = m.coords.iter().map(|c| num(c.initial)).collect();
    if !array(
        &mut o,
        0,
        &format!("pub const INITIAL_Q: [f64; {n}] = "),
        &init,
        ";",
    ) {
        return None;
    }
    line!("/// Initial rates, from the spec.");
    let init: Vec<String> = m.coords.iter().map(|c| num(c.rate_initial)).collect();
    if !array(
        &mut o,
        0,
        &format!("pub const INITIAL_QD: [f64; {n}] = "),
        &init,
        ";",
    ) {
        return None;
    }
    line!("/// Subexpressions of the parameters alone, computed once per");
    line!("/// parameter set instead of at every evaluation.");
    line!("#[allow(unused_mut)]");
    line!("pub fn precompute(p: &Params) -> [f64; {n_pre}] {{");
    line!("    __body!(0);");
    line!("}}");
    o.push_str(&MODEL_ITEMS.replace("{n_pre}", &n_pre.to_string()));

    // Phase modules.
    let st = format!("&[f64; {n}]");
    for (k, _) in m.phases.iter().enumerate() {
        line!("/// Equations of one phase.");
        line!("pub mod phase{k} {{");
        line!("    use super::Params;");
        for (idx, spec) in specs.iter().enumerate().filter(|(_, s)| s.phase == k) {
            line!("    __pieces!({});", idx + 1);
            if matches!(spec.name, "mass_matrix" | "rhs" | "mass_matrix_rhs") {
                line!("    #[inline]");
            }
            let (params, _) = fn_params(spec.name, n, n_pre, spec.roots.len(), false);
            let outputs = matches!(spec.name, "outputs" | "events");
            let ret = if spec.stores.is_none() {
                " -> f64 {"
            } else {
                " {"
            };
            signature(&mut o, 4, &format!("pub fn {}", spec.name), &params, ret);
            if outputs {
                line!(
                    "        let Some(out) = out.first_chunk_mut::<{}>() else {{ return }};",
                    spec.roots.len()
                );
            }
            line!("        __body!({});", idx + 1);
            line!("    }}");
        }
        line!("}}");
    }

    // The trait impl: dispatch on the phase.
    line!("impl ::launcher_core::Model<{n}> for Model {{");
    o.push_str(&TRAIT_HEAD.replace("{n}", &n.to_string()));
    let mat = format!("&mut [[f64; {n}]; {n}]");
    let vec = format!("&mut [f64; {n}]");
    let methods: [(&str, bool, Vec<String>, &str, &str); 13] = [
        (
            "mass_matrix",
            true,
            vec![format!("a: {mat}")],
            "t, q, a",
            " {",
        ),
        (
            "rhs",
            true,
            vec![format!("qd: {st}"), format!("s: {vec}")],
            "t, q, qd, s",
            " {",
        ),
        (
            "mass_matrix_rhs",
            true,
            vec![
                format!("qd: {st}"),
                format!("a: {mat}"),
                format!("s: {vec}"),
            ],
            "t, q, qd, a, s",
            " {",
        ),
        (
            "potential_gradient",
            false,
            vec![format!("g: {vec}")],
            "t, q, g",
            " {",
        ),
        (
            "potential_hessian",
            false,
            vec![format!("h: {mat}")],
            "t, q, h",
            " {",
        ),
        (
            "rhs_jacobian_q",
            false,
            vec![format!("qd: {st}"), format!("j: {mat}")],
            "t, q, qd, j",
            " {",
        ),
        (
            "rhs_jacobian_qd",
            false,
            vec![format!("qd: {st}"), format!("j: {mat}")],
            "t, q, qd, j",
            " {",
        ),
        (
            "kinetic_energy",
            false,
            vec![format!("qd: {st}")],
            "t, q, qd",
            " -> f64 {",
        ),
        ("potential_energy", false, vec![], "t, q", " -> f64 {"),
        (
            "dissipation",
            false,
            vec![format!("qd: {st}")],
            "t, q, qd",
            " -> f64 {",
        ),
        (
            "generalized_forces",
            false,
            vec![format!("qd: {st}"), format!("f: {vec}")],
            "t, q, qd, f",
            " {",
        ),
        (
            "outputs",
            false,
            vec![format!("qd: {st}"), "out: &mut [f64]".to_string()],
            "t, q, qd, out",
            " {",
        ),
        (
            "events",
            false,
            vec![format!("qd: {st}"), "out: &mut [f64]".to_string()],
            "t, q, qd, out",
            " {",
        ),
    ];
    let nph = m.phases.len();
    for (name, inline, rest, call, ret) in methods {
        if inline {
            line!("    #[inline]");
        }
        let mut params = vec![
            "&self".to_string(),
            "t: f64".to_string(),
            format!("q: {st}"),
        ];
        params.extend(rest);
        signature(&mut o, 4, &format!("fn {name}"), &params, ret);
        line!("        match self.phase {{");
        for k in 0..nph {
            let arm = if k + 1 == nph {
                "_".to_string()
            } else {
                k.to_string()
            };
            line!("            {arm} => phase{k}::{name}(&self.params, &self.pre, {call}),");
        }
        line!("        }}");
        line!("    }}");
    }
    line!("}}");
    Some(o)
}

/// The model struct and its constructors (`{n_pre}`: the number of
/// precomputed values).
const MODEL_ITEMS: &str = "/// The model: parameters, the values precomputed from them, and the
/// current phase. The parameters are private so that the
/// precomputed values can never be stale: change them with
/// `set_param` or `set_params`.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    params: Params,
    pre: [f64; {n_pre}],
    /// Index of the current phase in `INFO.phases`.
    pub phase: usize,
}
impl Default for Model {
    fn default() -> Self {
        Self::with_params(Params::default())
    }
}
impl Model {
    /// The model with default parameters, in its first phase.
    pub fn new() -> Self {
        Self::default()
    }
    /// The model with the given parameters, in its first phase.
    pub fn with_params(params: Params) -> Self {
        Self {
            pre: precompute(&params),
            params,
            phase: 0,
        }
    }
    /// The current parameters.
    pub fn params(&self) -> &Params {
        &self.params
    }
    /// Replaces all parameters.
    pub fn set_params(&mut self, params: Params) {
        self.pre = precompute(&params);
        self.params = params;
    }
}
";

/// The methods of the trait impl that do not dispatch (`{n}`: the number
/// of coordinates).
const TRAIT_HEAD: &str = "    fn info(&self) -> &'static ::launcher_core::ModelInfo {
        &INFO
    }
    fn param(&self, name: &str) -> Option<f64> {
        self.params.get(name)
    }
    fn set_param(
        &mut self,
        name: &str,
        value: f64,
    ) -> Result<(), ::launcher_core::UnknownParameter> {
        self.params.set(name, value)?;
        self.pre = precompute(&self.params);
        Ok(())
    }
    fn initial_state(&self) -> ([f64; {n}], [f64; {n}]) {
        (INITIAL_Q, INITIAL_QD)
    }
    fn phase(&self) -> usize {
        self.phase
    }
    fn set_phase(&mut self, phase: usize) {
        self.phase = phase;
    }
";

#[cfg(test)]
mod tests {
    use super::*;

    fn lowered(name: &str) -> crate::lower::Lowered {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../model-spec")
            .join(format!("{name}.toml"));
        let text = std::fs::read_to_string(path).expect("spec");
        let spec = crate::spec::parse(&text, name).expect("parses");
        crate::lower::lower(&spec, name).expect("lowers")
    }

    /// The text scaffold equals prettyplease's, or declines; whether it
    /// was taken.
    fn check(m: &GenModel, n_pre: usize, must: bool, what: &str) -> bool {
        let specs = fn_specs(m);
        let slow = scaffold(m, n_pre, &specs).expect("formats");
        match fast_scaffold(m, n_pre, &specs) {
            Some(fast) => {
                if fast != slow {
                    let k = fast
                        .lines()
                        .zip(slow.lines())
                        .position(|(a, b)| a != b)
                        .unwrap_or(0);
                    panic!(
                        "{what}: line {}:\n  text:         {:?}\n  prettyplease: {:?}",
                        k + 1,
                        fast.lines().nth(k),
                        slow.lines().nth(k)
                    );
                }
                true
            }
            None => {
                assert!(!must, "{what}: the text scaffold declined");
                false
            }
        }
    }

    #[test]
    fn text_items_are_what_prettyplease_makes_of_them() {
        for name in [
            "launcher",
            "pendulum",
            "spring_mass_damper",
            "double_pendulum",
            "cart_pole",
        ] {
            let lw = lowered(name);
            for n_pre in [0, 7, 65, 1234] {
                assert!(check(&lw.model, n_pre, true, name));
            }
        }
    }

    /// Operations of `roots` before and after CSE, and the written body.
    fn counts(cas: &Cas, roots: &[Id]) -> (OpCounts, OpCounts, String) {
        let ops = ops_table(cas, &[]);
        let h = Hoist {
            slots: &[],
            ops: &ops,
        };
        let stores: Vec<String> = (0..roots.len()).map(|k| format!("out[{k}] = ")).collect();
        with_scratch(cas.len(), |sc| {
            let before = sc.tree_ops(cas, roots, h);
            let b = body(cas, sc, h, roots, Store::Lines(&stores), 8, "");
            (before, b.after, b.text)
        })
    }

    #[test]
    fn divisions_are_counted_where_they_are_written() {
        use crate::cas::SymKind;
        let mut cas = Cas::new();
        let [a, b, c] = ["a", "b", "c"].map(|n| {
            let s = cas.symbol(n, SymKind::Param);
            cas.sym(s)
        });
        // a * b / c: one multiplication, one division.
        let ab = cas.mul(a, b);
        let abc = cas.div(ab, c);
        let (before, after, text) = counts(&cas, &[abc]);
        assert!(text.contains("p.a * p.b / p.c"), "{text}");
        assert_eq!((before.muls, before.divs), (1.0, 1.0));
        assert_eq!((after.muls, after.divs), (1.0, 1.0));
        // 1 / c alone: one division; c^-0.5 alone: a square root and a division.
        let one = cas.num(1.0);
        let r = cas.div(one, c);
        let mh = cas.num(-0.5);
        let rs = cas.pow(c, mh);
        let (before, after, text) = counts(&cas, &[r, rs]);
        assert!(
            text.contains("1.0 / p.c;") && text.contains("1.0 / p.c.sqrt()"),
            "{text}"
        );
        assert_eq!((before.divs, before.calls), (2.0, 1.0));
        assert_eq!((after.divs, after.calls), (2.0, 1.0));
        // a / c and b / c: without CSE two divisions; with it 1 / c is
        // computed once and multiplied by.
        let ac = cas.div(a, c);
        let bc = cas.div(b, c);
        let (before, after, text) = counts(&cas, &[ac, bc]);
        assert_eq!((before.muls, before.divs), (0.0, 2.0), "{text}");
        assert_eq!((after.muls, after.divs), (2.0, 1.0), "{text}");
    }

    #[test]
    fn calls_are_counted_by_function() {
        for name in [
            "launcher",
            "pendulum",
            "spring_mass_damper",
            "double_pendulum",
            "cart_pole",
        ] {
            let lw = lowered(name);
            let (_, stats) = emit_model(&lw.cas, &lw.model);
            for f in &stats.functions {
                for c in [f.before, f.after] {
                    let sum: f64 = c.calls_by_function.iter().sum();
                    assert_eq!(sum, c.calls, "{name} {} {}", f.phase, f.function);
                }
            }
            if name == "pendulum" {
                // V = -m g l cos(theta); S = -m g l sin(theta) - c theta'.
                let get = |func: &str| {
                    stats
                        .functions
                        .iter()
                        .find(|f| f.function == func)
                        .map(|f| f.after.calls_text())
                };
                assert_eq!(get("rhs").as_deref(), Some("sin 1"));
                assert_eq!(get("potential_energy").as_deref(), Some("cos 1"));
                assert_eq!(get("mass_matrix").as_deref(), Some("-"));
            }
        }
    }

    #[test]
    fn text_items_on_edge_cases() {
        let base = lowered("double_pendulum").model;
        let mut cases: Vec<(String, GenModel)> = Vec::new();
        let mut one = base.clone();
        one.params.truncate(1);
        one.params[0].name = "a".into();
        cases.push(("one short parameter".into(), one.clone()));
        for len in [2, 5, 9, 12, 20, 28, 40] {
            let mut m = base.clone();
            m.params.truncate(2);
            m.params[0].name = "p".repeat(len);
            m.params[1].default = -1.5e-7;
            cases.push((format!("names of {len}"), m));
        }
        let mut none = base.clone();
        none.params.clear();
        cases.push(("no parameters".into(), none));
        let mut odd = base.clone();
        odd.params[0].description = "a \"quoted\" back\\slash, 45°, {braces}".into();
        odd.params[1].default = f64::NAN;
        odd.coords[0].range = (-2.5e-9, f64::INFINITY);
        odd.name = "x".into();
        odd.description = String::new();
        cases.push(("odd strings and numbers".into(), odd));
        let mut out1 = base.clone();
        out1.outputs.truncate(1);
        out1.outputs[0].name = "x".into();
        out1.outputs[0].unit = String::new();
        out1.outputs[0].description = String::new();
        out1.phases[0].name = "a".into();
        out1.phases[0].description = String::new();
        cases.push(("one short output and phase".into(), out1));
        let mut many = base.clone();
        while many.coords.len() < 21 {
            let mut c = many.coords[0].clone();
            c.initial = 0.123456789;
            many.coords.push(c);
        }
        cases.push(("many coordinates".into(), many.clone()));
        many.phases[0].frozen = (0..21).collect();
        cases.push(("a long list of frozen coordinates".into(), many));
        let mut tab = base.clone();
        tab.params[0].description = "tab\there".into();
        cases.push(("a tab in a doc string".into(), tab));
        let mut huge = base.clone();
        huge.coords[0].range = (-1e300, 1.0);
        cases.push(("a number of 300 digits".into(), huge));
        let mut phases = base.clone();
        while phases.phases.len() < 3 {
            phases.phases.push(phases.phases[0].clone());
        }
        cases.push(("three phases".into(), phases));
        let mut declined = Vec::new();
        for (what, m) in &cases {
            for n_pre in [0, 3, 123] {
                if !check(m, n_pre, false, what) {
                    declined.push(what.as_str());
                }
            }
        }
        // What the text rules do not cover: match arms over the margin, a
        // simple array that would be filled over several lines, a doc
        // comment prettyplease writes as an attribute, a line over the
        // margin.
        declined.dedup();
        assert_eq!(
            declined,
            [
                "names of 40",
                "a long list of frozen coordinates",
                "a tab in a doc string",
                "a number of 300 digits"
            ]
        );
    }
}

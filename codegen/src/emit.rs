//! Emission: CAS expressions to flat, allocation-free Rust functions.
//!
//! Each generated function takes the parameters, the time and the state and
//! writes into fixed-size arrays. Its body is a list of `let` bindings, one
//! per subexpression used more than once (common subexpression elimination
//! is a walk over the DAG's ids, children first), followed by the stores.
//! Only CAS nodes become code: parameter fields and string literals are the
//! only places a spec's names appear, and those names are validated
//! identifiers.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};

use crate::cas::{Cas, Func, Id, Node, SymKind};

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
}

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
    }
}

impl std::fmt::Display for OpCounts {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} add, {} mul, {} div, {} call, {} select",
            self.adds, self.muls, self.divs, self.calls, self.selects
        )
    }
}

/// Operations of one node, its children taken as given; factors in
/// `hoisted` are precomputed values (a reciprocal there is a multiplication).
fn node_ops(cas: &Cas, id: Id, hoisted: &BTreeMap<Id, usize>) -> OpCounts {
    let mut o = OpCounts::default();
    match cas.node(id) {
        Node::Const(_) | Node::Sym(_) => {}
        Node::Add(ts) => o.adds = (ts.len() - 1) as f64,
        Node::Mul(fs) => {
            let mut num = 0usize;
            let mut den = 0usize;
            for &f in fs.iter() {
                if hoisted.contains_key(&f) {
                    num += 1;
                    continue;
                }
                match cas.node(f) {
                    Node::Const(b) if f64::from_bits(*b) == -1.0 => {}
                    Node::Pow(_, e) if cas.as_const(*e).is_some_and(|e| e < 0.0) => den += 1,
                    _ => num += 1,
                }
            }
            o.muls = num.saturating_sub(1) as f64 + den.saturating_sub(1) as f64;
            if den > 0 {
                o.divs = 1.0;
            }
        }
        Node::Pow(_, e) => match cas.as_const(*e) {
            Some(-1.0) => o.divs = 1.0,
            Some(v) if v.fract() == 0.0 && v.abs() <= 64.0 => {
                // powi by repeated squaring.
                let n = v.abs() as u32;
                o.muls = (31 - n.leading_zeros() + n.count_ones() - 1) as f64;
                if v < 0.0 {
                    o.divs = 1.0;
                }
            }
            _ => o.calls = 1.0,
        },
        Node::Func(Func::Abs, _) => o.selects = 1.0,
        Node::Func(Func::Sign, _) => o.selects = 1.0,
        Node::Func(..) | Node::Atan2(..) => o.calls = 1.0,
        Node::Min(..) | Node::Max(..) | Node::IfPos(..) => o.selects = 1.0,
    }
    o
}

/// A straight-line function body over some roots.
struct Body {
    lets: Vec<TokenStream>,
    /// Root expressions as token streams (a bound name or an inline tree).
    roots: Vec<TokenStream>,
    before: OpCounts,
    after: OpCounts,
}

struct Emitter<'a> {
    cas: &'a Cas,
    /// Bound name of a node, once its `let` is emitted.
    bound: BTreeMap<Id, TokenStream>,
}

/// Binding strength of emitted expressions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum P {
    Sum = 1,
    Prod = 2,
    Unary = 3,
    Atom = 4,
}

impl Emitter<'_> {
    fn wrap(ts: TokenStream, p: P, min: P) -> TokenStream {
        if p < min {
            quote!((#ts))
        } else {
            ts
        }
    }

    /// An expression for `id` with at least binding strength `min`.
    fn expr(&self, id: Id, min: P) -> TokenStream {
        let (ts, p) = self.expr_p(id);
        Self::wrap(ts, p, min)
    }

    fn number(v: f64) -> (TokenStream, P) {
        if v.is_nan() {
            (quote!(f64::NAN), P::Atom)
        } else if v.is_infinite() {
            if v > 0.0 {
                (quote!(f64::INFINITY), P::Atom)
            } else {
                (quote!(f64::NEG_INFINITY), P::Atom)
            }
        } else if v < 0.0 {
            let l = Literal::f64_unsuffixed(-v);
            (quote!(-#l), P::Unary)
        } else {
            let l = Literal::f64_unsuffixed(v);
            (quote!(#l), P::Atom)
        }
    }

    fn expr_p(&self, id: Id) -> (TokenStream, P) {
        if let Some(name) = self.bound.get(&id) {
            return (name.clone(), P::Atom);
        }
        let cas = self.cas;
        match cas.node(id) {
            Node::Const(b) => Self::number(f64::from_bits(*b)),
            Node::Sym(s) => {
                let ts = match cas.sym_kind(*s) {
                    SymKind::Param => {
                        let f = format_ident!("{}", cas.sym_name(*s));
                        quote!(p.#f)
                    }
                    SymKind::Coord(i) => {
                        let i = Literal::usize_unsuffixed(i);
                        quote!(q[#i])
                    }
                    SymKind::Rate(i) => {
                        let i = Literal::usize_unsuffixed(i);
                        quote!(qd[#i])
                    }
                    SymKind::Time => quote!(t),
                    // Placeholders never reach emitted code; a NaN makes a
                    // mistake visible instead of silently wrong.
                    SymKind::Temp => quote!(f64::NAN),
                };
                (ts, P::Atom)
            }
            Node::Add(ts) => {
                let mut out = TokenStream::new();
                for (k, &t) in ts.iter().enumerate() {
                    let (neg, e, p) = self.signed(t);
                    let e = Self::wrap(e, p, P::Prod);
                    match (k, neg) {
                        (0, false) => out.extend(e),
                        (0, true) => out.extend(quote!(-#e)),
                        (_, false) => out.extend(quote!(+ #e)),
                        (_, true) => out.extend(quote!(- #e)),
                    }
                }
                (out, P::Sum)
            }
            Node::Mul(_) => {
                let (neg, body, p) = self.signed(id);
                if neg {
                    let b = Self::wrap(body, p, P::Unary);
                    (quote!(-#b), P::Unary)
                } else {
                    (body, p)
                }
            }
            Node::Pow(b, e) => match cas.as_const(*e) {
                Some(ev) if ev < 0.0 => {
                    let d = self.power(*b, -ev, P::Atom);
                    (quote!(1.0 / #d), P::Prod)
                }
                Some(ev) => (self.power(*b, ev, P::Atom), P::Atom),
                None => {
                    let b = self.expr(*b, P::Atom);
                    let e = self.expr(*e, P::Sum);
                    (quote!(#b.powf(#e)), P::Atom)
                }
            },
            Node::Func(f, a) => {
                let x = self.expr(*a, P::Atom);
                let ts = match f {
                    Func::Sin => quote!(#x.sin()),
                    Func::Cos => quote!(#x.cos()),
                    Func::Tan => quote!(#x.tan()),
                    Func::Asin => quote!(#x.asin()),
                    Func::Acos => quote!(#x.acos()),
                    Func::Atan => quote!(#x.atan()),
                    Func::Exp => quote!(#x.exp()),
                    Func::Ln => quote!(#x.ln()),
                    Func::Abs => quote!(#x.abs()),
                    Func::Sign => {
                        quote!(if #x > 0.0 { 1.0 } else if #x < 0.0 { -1.0 } else { 0.0 })
                    }
                };
                (ts, P::Atom)
            }
            Node::Atan2(y, x) => {
                let y = self.expr(*y, P::Atom);
                let x = self.expr(*x, P::Sum);
                (quote!(#y.atan2(#x)), P::Atom)
            }
            Node::Min(a, b) => {
                let a = self.expr(*a, P::Atom);
                let b = self.expr(*b, P::Sum);
                (quote!(#a.min(#b)), P::Atom)
            }
            Node::Max(a, b) => {
                let a = self.expr(*a, P::Atom);
                let b = self.expr(*b, P::Sum);
                (quote!(#a.max(#b)), P::Atom)
            }
            Node::IfPos(c, a, b) => {
                let c = self.expr(*c, P::Sum);
                let a = self.expr(*a, P::Sum);
                let b = self.expr(*b, P::Sum);
                (quote!(if #c > 0.0 { #a } else { #b }), P::Atom)
            }
        }
    }

    /// `b ^ e` for a positive constant `e`.
    fn power(&self, b: Id, e: f64, min: P) -> TokenStream {
        let base = self.expr(b, P::Atom);
        let ts = if e == 1.0 {
            return self.expr(b, min);
        } else if e == 0.5 {
            quote!(#base.sqrt())
        } else if e.fract() == 0.0 && e <= 64.0 {
            let n = Literal::i32_unsuffixed(e as i32);
            quote!(#base.powi(#n))
        } else {
            let l = Literal::f64_unsuffixed(e);
            quote!(#base.powf(#l))
        };
        Self::wrap(ts, P::Atom, min)
    }

    /// Splits `id` into a sign and a magnitude expression, so that a sum
    /// can print `a - b*c` instead of `a + -b*c`.
    fn signed(&self, id: Id) -> (bool, TokenStream, P) {
        if self.bound.contains_key(&id) {
            let (e, p) = self.expr_p(id);
            return (false, e, p);
        }
        let cas = self.cas;
        match cas.node(id) {
            Node::Const(b) if f64::from_bits(*b) < 0.0 => {
                let (e, p) = Self::number(-f64::from_bits(*b));
                (true, e, p)
            }
            Node::Mul(fs) => {
                let mut coeff_neg = false;
                let mut num: Vec<TokenStream> = Vec::new();
                let mut den: Vec<TokenStream> = Vec::new();
                for &f in fs.iter() {
                    if self.bound.contains_key(&f) {
                        num.push(self.expr(f, P::Unary));
                        continue;
                    }
                    match cas.node(f) {
                        Node::Const(b) if f64::from_bits(*b) == -1.0 => coeff_neg = true,
                        Node::Const(b) if f64::from_bits(*b) < 0.0 => {
                            coeff_neg = true;
                            num.push(Self::number(-f64::from_bits(*b)).0);
                        }
                        Node::Pow(b, e) if cas.as_const(*e).is_some_and(|e| e < 0.0) => {
                            let ev = -cas.as_const(*e).unwrap_or(-1.0);
                            den.push(self.power(*b, ev, P::Atom));
                        }
                        _ => num.push(self.expr(f, P::Unary)),
                    }
                }
                let mut body = if num.is_empty() {
                    quote!(1.0)
                } else {
                    let first = &num[0];
                    let rest = &num[1..];
                    quote!(#first #(* #rest)*)
                };
                if !den.is_empty() {
                    let d = if den.len() == 1 {
                        den[0].clone()
                    } else {
                        let first = &den[0];
                        let rest = &den[1..];
                        quote!((#first #(* #rest)*))
                    };
                    body = quote!(#body / #d);
                }
                (coeff_neg, body, P::Prod)
            }
            _ => {
                let (e, p) = self.expr_p(id);
                (false, e, p)
            }
        }
    }
}

/// Nodes reachable from `roots` without descending into `stop`, in
/// increasing id order (children first).
fn reachable_until(cas: &Cas, roots: &[Id], stop: &BTreeMap<Id, usize>) -> Vec<Id> {
    let mut seen: std::collections::BTreeSet<Id> = std::collections::BTreeSet::new();
    let mut stack: Vec<Id> = roots.to_vec();
    while let Some(n) = stack.pop() {
        if !seen.insert(n) {
            continue;
        }
        if stop.contains_key(&n) {
            continue;
        }
        stack.extend(cas.children(n));
    }
    seen.into_iter().collect()
}

/// Builds the body of a function computing `roots`; nodes in `hoisted` are
/// read from the model's precomputed parameter values (`c[k]`) instead.
fn body(cas: &Cas, roots: &[Id], hoisted: &BTreeMap<Id, usize>) -> Body {
    let order = reachable_until(cas, roots, hoisted);
    let mut uses: BTreeMap<Id, u32> = BTreeMap::new();
    for &id in &order {
        if hoisted.contains_key(&id) {
            continue;
        }
        for c in cas.children(id) {
            *uses.entry(c).or_insert(0) += 1;
        }
    }
    for &r in roots {
        *uses.entry(r).or_insert(0) += 1;
    }
    // Tree occurrences (how often each node would be computed without CSE
    // and without hoisting): a walk over the whole DAG below the roots.
    let full = cas.reachable(roots);
    let mut occ: BTreeMap<Id, f64> = BTreeMap::new();
    for &r in roots {
        *occ.entry(r).or_insert(0.0) += 1.0;
    }
    let mut before = OpCounts::default();
    for &id in full.iter().rev() {
        let k = occ.get(&id).copied().unwrap_or(0.0);
        before.add_scaled(&node_ops(cas, id, &BTreeMap::new()), k);
        for c in cas.children(id) {
            *occ.entry(c).or_insert(0.0) += k;
        }
    }
    let mut after = OpCounts::default();
    for &id in &order {
        if !hoisted.contains_key(&id) {
            after.add_scaled(&node_ops(cas, id, hoisted), 1.0);
        }
    }
    let mut em = Emitter {
        cas,
        bound: BTreeMap::new(),
    };
    for (&id, &k) in hoisted {
        let k = Literal::usize_unsuffixed(k);
        em.bound.insert(id, quote!(c[#k]));
    }
    let mut lets = Vec::new();
    for &id in &order {
        if hoisted.contains_key(&id) {
            continue;
        }
        let leaf = matches!(cas.node(id), Node::Const(_) | Node::Sym(_));
        let negation = matches!(cas.node(id), Node::Mul(fs) if fs.len() == 2 && fs.iter().any(|&f| cas.is_const(f, -1.0)) && fs.iter().all(|&f| matches!(cas.node(f), Node::Const(_) | Node::Sym(_))));
        if leaf || negation || uses.get(&id).copied().unwrap_or(0) < 2 {
            continue;
        }
        let name = format_ident!("x{}", id.0);
        let e = em.expr(id, P::Sum);
        lets.push(quote!(let #name = #e;));
        em.bound.insert(id, quote!(#name));
    }
    let roots = roots.iter().map(|&r| em.expr(r, P::Sum)).collect();
    Body {
        lets,
        roots,
        before,
        after,
    }
}

/// The maximal subexpressions of `roots` that depend on parameters only
/// (and are not a bare parameter or constant): they are computed once per
/// parameter set, not at every evaluation. Numbered in id order.
fn parameter_only(cas: &Cas, roots: &[Id]) -> BTreeMap<Id, usize> {
    let max = roots.iter().map(|r| r.index() + 1).max().unwrap_or(0);
    // Bottom-up flag over the arena prefix: ids are a topological order.
    let mut param_only = vec![false; max];
    for i in 0..max {
        let id = Id(i as u32);
        param_only[i] = match cas.node(id) {
            Node::Const(_) => true,
            Node::Sym(s) => cas.sym_kind(*s) == SymKind::Param,
            _ => cas.children(id).iter().all(|c| param_only[c.index()]),
        };
    }
    let mut found: std::collections::BTreeSet<Id> = std::collections::BTreeSet::new();
    let mut seen = vec![false; max];
    let mut stack: Vec<Id> = roots.to_vec();
    while let Some(n) = stack.pop() {
        if std::mem::replace(&mut seen[n.index()], true) {
            continue;
        }
        let leaf = matches!(cas.node(n), Node::Const(_) | Node::Sym(_));
        if leaf {
            continue;
        }
        if param_only[n.index()] {
            found.insert(n);
            continue;
        }
        stack.extend(cas.children(n));
    }
    found
        .into_iter()
        .enumerate()
        .map(|(k, id)| (id, k))
        .collect()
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

/// Operation counts of every generated function of a model, by phase.
#[derive(Debug, Clone, Default)]
pub struct Stats {
    /// `(phase, function, before CSE, after CSE)`.
    pub functions: Vec<(String, String, OpCounts, OpCounts)>,
}

impl Stats {
    /// A table, one line per function.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{:<8} {:<22} {:>12} {:>12}   after CSE: add mul div call select",
            "phase", "function", "ops no CSE", "ops CSE"
        );
        for (ph, f, b, a) in &self.functions {
            let _ = writeln!(
                s,
                "{:<8} {:<22} {:>12} {:>12}   {} {} {} {} {}",
                ph,
                f,
                b.total(),
                a.total(),
                a.adds,
                a.muls,
                a.divs,
                a.calls,
                a.selects
            );
        }
        s
    }
}

fn lit(s: &str) -> Literal {
    Literal::string(s)
}

fn f(v: f64) -> TokenStream {
    Emitter::number(v).0
}

/// Emits the module of one model; returns the formatted source and the
/// operation counts.
pub fn emit_model(cas: &Cas, m: &GenModel) -> (String, Stats) {
    let n = m.coords.len();
    let nl = Literal::usize_unsuffixed(n);
    let n_out = Literal::usize_unsuffixed(m.outputs.len());
    let n_ev = Literal::usize_unsuffixed(m.events.len());
    let mut stats = Stats::default();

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
    let hoisted = parameter_only(cas, &all_roots);
    let n_pre = Literal::usize_unsuffixed(hoisted.len());
    let pre_fn = {
        let roots: Vec<Id> = hoisted.keys().copied().collect();
        let b = body(cas, &roots, &BTreeMap::new());
        stats
            .functions
            .push(("-".to_string(), "precompute".to_string(), b.before, b.after));
        let lets = &b.lets;
        let vals = &b.roots;
        quote! {
            /// Subexpressions of the parameters alone, computed once per
            /// parameter set instead of at every evaluation.
            pub fn precompute(p: &Params) -> [f64; #n_pre] {
                #(#lets)*
                [#(#vals),*]
            }
        }
    };

    // Phase modules.
    let mut phase_mods = Vec::new();
    for (k, ph) in m.phases.iter().enumerate() {
        let modname = format_ident!("phase{}", k);
        let eq = &ph.eq;
        let mut fns = Vec::new();
        let mut rec = |fname: &str, b: &Body| {
            stats
                .functions
                .push((ph.name.clone(), fname.to_string(), b.before, b.after));
        };
        // Matrix-valued functions write the whole matrix.
        let mat_roots = |mat: &Vec<Vec<Id>>| -> Vec<Id> { mat.iter().flatten().copied().collect() };
        let mat_stores =
            |target: &proc_macro2::Ident, b: &Body, offset: usize| -> Vec<TokenStream> {
                (0..n * n)
                    .map(|idx| {
                        let (i, j) = (
                            Literal::usize_unsuffixed(idx / n),
                            Literal::usize_unsuffixed(idx % n),
                        );
                        let e = &b.roots[offset + idx];
                        quote!(#target[#i][#j] = #e;)
                    })
                    .collect()
            };
        let vec_stores = |target: &proc_macro2::Ident,
                          b: &Body,
                          offset: usize,
                          len: usize|
         -> Vec<TokenStream> {
            (0..len)
                .map(|i| {
                    let e = &b.roots[offset + i];
                    let i = Literal::usize_unsuffixed(i);
                    quote!(#target[#i] = #e;)
                })
                .collect()
        };
        let a_id = format_ident!("a");
        let s_id = format_ident!("s");
        {
            let b = body(cas, &mat_roots(&eq.mass), &hoisted);
            rec("mass_matrix", &b);
            let lets = &b.lets;
            let st = mat_stores(&a_id, &b, 0);
            fns.push(quote! {
                #[inline]
                pub fn mass_matrix(p: &Params, c: &[f64; #n_pre], t: f64, q: &[f64; #nl], a: &mut [[f64; #nl]; #nl]) {
                    #(#lets)*
                    #(#st)*
                }
            });
        }
        {
            let b = body(cas, &eq.rhs, &hoisted);
            rec("rhs", &b);
            let lets = &b.lets;
            let st = vec_stores(&s_id, &b, 0, n);
            fns.push(quote! {
                #[inline]
                pub fn rhs(p: &Params, c: &[f64; #n_pre], t: f64, q: &[f64; #nl], qd: &[f64; #nl], s: &mut [f64; #nl]) {
                    #(#lets)*
                    #(#st)*
                }
            });
        }
        {
            let mut roots = mat_roots(&eq.mass);
            roots.extend(eq.rhs.iter().copied());
            let b = body(cas, &roots, &hoisted);
            rec("mass_matrix_rhs", &b);
            let lets = &b.lets;
            let st1 = mat_stores(&a_id, &b, 0);
            let st2 = vec_stores(&s_id, &b, n * n, n);
            fns.push(quote! {
                #[inline]
                pub fn mass_matrix_rhs(p: &Params, c: &[f64; #n_pre], t: f64, q: &[f64; #nl], qd: &[f64; #nl], a: &mut [[f64; #nl]; #nl], s: &mut [f64; #nl]) {
                    #(#lets)*
                    #(#st1)*
                    #(#st2)*
                }
            });
        }
        {
            let g_id = format_ident!("g");
            let b = body(cas, &eq.potential_gradient, &hoisted);
            rec("potential_gradient", &b);
            let lets = &b.lets;
            let st = vec_stores(&g_id, &b, 0, n);
            fns.push(quote! {
                pub fn potential_gradient(p: &Params, c: &[f64; #n_pre], t: f64, q: &[f64; #nl], g: &mut [f64; #nl]) {
                    #(#lets)*
                    #(#st)*
                }
            });
        }
        for (fname, mat, args) in [
            ("potential_hessian", &eq.potential_hessian, false),
            ("rhs_jacobian_q", &eq.rhs_jacobian_q, true),
            ("rhs_jacobian_qd", &eq.rhs_jacobian_qd, true),
        ] {
            let j_id = format_ident!("j");
            let b = body(cas, &mat_roots(mat), &hoisted);
            rec(fname, &b);
            let lets = &b.lets;
            let st = mat_stores(&j_id, &b, 0);
            let fi = format_ident!("{}", fname);
            let qd_arg = if args {
                quote!(qd: &[f64; #nl],)
            } else {
                quote!()
            };
            fns.push(quote! {
                pub fn #fi(p: &Params, c: &[f64; #n_pre], t: f64, q: &[f64; #nl], #qd_arg j: &mut [[f64; #nl]; #nl]) {
                    #(#lets)*
                    #(#st)*
                }
            });
        }
        for (fname, root, with_qd) in [
            ("kinetic_energy", eq.kinetic, true),
            ("potential_energy", eq.potential, false),
            ("dissipation", eq.dissipation, true),
        ] {
            let b = body(cas, &[root], &hoisted);
            rec(fname, &b);
            let lets = &b.lets;
            let e = &b.roots[0];
            let fi = format_ident!("{}", fname);
            let qd_arg = if with_qd {
                quote!(qd: &[f64; #nl],)
            } else {
                quote!()
            };
            fns.push(quote! {
                pub fn #fi(p: &Params, c: &[f64; #n_pre], t: f64, q: &[f64; #nl], #qd_arg) -> f64 {
                    #(#lets)*
                    #e
                }
            });
        }
        {
            let f_id = format_ident!("f");
            let b = body(cas, &eq.forces, &hoisted);
            rec("generalized_forces", &b);
            let lets = &b.lets;
            let st = vec_stores(&f_id, &b, 0, n);
            fns.push(quote! {
                pub fn generalized_forces(p: &Params, c: &[f64; #n_pre], t: f64, q: &[f64; #nl], qd: &[f64; #nl], f: &mut [f64; #nl]) {
                    #(#lets)*
                    #(#st)*
                }
            });
        }
        for (fname, roots) in [("outputs", &ph.outputs), ("events", &ph.events)] {
            let o_id = format_ident!("out");
            let b = body(cas, roots, &hoisted);
            rec(fname, &b);
            let lets = &b.lets;
            let st = vec_stores(&o_id, &b, 0, roots.len());
            let fi = format_ident!("{}", fname);
            let len = Literal::usize_unsuffixed(roots.len());
            fns.push(quote! {
                pub fn #fi(p: &Params, c: &[f64; #n_pre], t: f64, q: &[f64; #nl], qd: &[f64; #nl], out: &mut [f64]) {
                    let Some(out) = out.first_chunk_mut::<#len>() else { return };
                    #(#lets)*
                    #(#st)*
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
    let known = lit(&m
        .params
        .iter()
        .map(|p| p.name.as_str())
        .collect::<Vec<_>>()
        .join(", "));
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
                            known: #known.to_string(),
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
    let file: syn::File = match syn::parse2(code) {
        Ok(f) => f,
        // The emitter builds the tokens itself, so a parse failure is a bug
        // in this module; report it as a compile error in the output.
        Err(e) => {
            let msg = format!("internal error: generated code does not parse: {e}");
            return (format!("compile_error!({msg:?});\n"), stats);
        }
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
        "// Operation counts per function (without CSE / with CSE):"
    );
    for line in stats.table().lines() {
        let _ = writeln!(out, "//   {line}");
    }
    out.push('\n');
    out.push_str(&prettyplease::unparse(&file));
    (out, stats)
}

//! Emission: CAS expressions to tapes, and tapes to flat, allocation-free
//! Rust functions.
//!
//! Each generated function takes the parameters, the time and the state and
//! writes into fixed-size arrays. Its body is made in two steps:
//!
//! 1. `cse.rs`: the nodes it needs become a [`Tape`], one flat list of
//!    IEEE operations grouped into statements (a `let` per shared
//!    subexpression, partial results where a statement would compute more
//!    than a few operations, the stores), chosen from the expressions
//!    alone; products that have factors in common multiply them once
//!    (`share.rs`). Subexpressions of the parameters alone are computed once
//!    per parameter set by `precompute` and read from the array `c`.
//! 2. `render.rs`: each statement of the tape becomes text laid out as
//!    prettyplease lays it out: one line where it fits, else broken by
//!    prettyplease itself (`layout.rs`), so that formatting the whole file
//!    again changes nothing (tested).
//!
//! The operation counts (`count.rs`) are the costs of the tape's
//! instructions; a function over [`EmitOptions::piece_ops`] operations is
//! cut at statement boundaries into pieces (`pieces.rs`) that share one CSE
//! through an array; the items around the bodies (`items.rs`) are written
//! with the bodies spliced in. Only CAS nodes become code: parameter
//! fields and string literals are the only places a spec's names appear,
//! and those names are validated identifiers.
//!
//! [`tapes`] gives the tapes alone, for the interpreter
//! ([`crate::tape::Program`]), which computes bit for bit what the
//! generated code computes.

mod count;
mod cse;
mod function;
mod items;
mod layout;
mod model;
mod pieces;
mod render;
mod share;

use std::fmt::Write as _;

use crate::cas::{Cas, Id, Node, SymKind};
use crate::tape::{Operand, Tape};

pub use count::{FunctionStats, OpCounts, Stats, CALL_NAMES};
pub use function::{Function, Target};
pub use model::{GenModel, PhaseGen};

use cse::{Context, NONE};
use items::FnSpec;
use render::{Render, Stores};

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

/// The tapes of every generated function of a model.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelTapes {
    /// `precompute`: the subexpressions of the parameters alone, read by
    /// every other tape as [`crate::tape::Operand::Pre`]. It reads the
    /// parameters only.
    pub precompute: Tape,
    /// Per phase, the tape of every [`Function`], indexed by
    /// [`Function::index`].
    pub phases: Vec<Vec<Tape>>,
    /// The CAS node of each precomputed value (`Operand::Pre(k)` is
    /// `precomputed[k]`).
    pub precomputed: Vec<Id>,
    /// Per set of equations, where its gravity direction is found when it
    /// depends on parameters (a constant, a parameter or a precomputed
    /// value per entry), for the runtime's check that it is a unit vector.
    pub gravity: Vec<Option<[Operand; 3]>>,
}

impl ModelTapes {
    /// The tape of `f` in `phase`.
    pub fn get(&self, phase: usize, f: Function) -> &Tape {
        &self.phases[phase][f.index()]
    }

    /// Number of precomputed values.
    pub fn n_pre(&self) -> usize {
        self.precompute.outputs
    }

    /// The precomputed values for the parameter values `params`: the tape
    /// `precompute` evaluated on them alone.
    pub fn precompute_values(&self, params: &[f64]) -> Vec<f64> {
        let mut pre = vec![0.0; self.n_pre()];
        let only_params = crate::tape::Inputs {
            params,
            pre: &[],
            t: 0.0,
            q: &[],
            qd: &[],
        };
        self.precompute
            .eval(&only_params, &mut Vec::new(), &mut pre);
        pre
    }
}

/// The bodies of a model: body 0 is `precompute`, body `k + 1` the
/// function `specs[k]`.
enum Body {
    Precompute,
    Phase(Function),
}

/// Where a body stores its values.
struct BodyStores {
    body: Body,
    n: usize,
}

impl Stores for BodyStores {
    fn place(&self, k: usize) -> Option<render::Place> {
        match self.body {
            Body::Precompute => Some(("pre", k, None)),
            Body::Phase(f) => f.store_place(k, self.n),
        }
    }
    fn tail(&self) -> bool {
        matches!(self.body, Body::Phase(f) if f.is_scalar())
    }
}

impl BodyStores {
    fn indent(&self) -> usize {
        match self.body {
            Body::Precompute => 4,
            Body::Phase(_) => 8,
        }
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

/// The nodes whose parameter-only parts are precomputed: the roots of
/// every function and, where it depends on parameters, each phase's
/// gravity direction (the runtime reads it from the precomputed values).
fn hoisting_roots<'a>(roots: impl Iterator<Item = &'a Id>, m: &'a GenModel) -> Vec<Id> {
    let gravity = m
        .phases
        .iter()
        .flat_map(|p| p.gravity_direction.iter().flatten());
    roots.chain(gravity).copied().collect()
}

/// Where each set's gravity direction is found at run time, when it
/// depends on parameters: each entry a constant, a parameter or a
/// precomputed value (`hoisted`, sorted by id, holds every entry that is
/// neither, by [`hoisting_roots`]).
fn gravity_operands(cas: &Cas, m: &GenModel, hoisted: &[Id]) -> Vec<Option<[Operand; 3]>> {
    let operand = |x: Id| -> Option<Operand> {
        match cas.node(x) {
            Node::Const(bits) => Some(Operand::Const(f64::from_bits(*bits))),
            Node::Sym(s) => (m.info.params.iter())
                .position(|p| p.name == cas.sym_name(*s))
                .map(|k| Operand::Param(k as u32)),
            _ => hoisted
                .binary_search(&x)
                .ok()
                .map(|k| Operand::Pre(k as u32)),
        }
    };
    (m.phases.iter())
        .map(|ph| {
            let [a, b, c] = ph.gravity_direction?;
            Some([operand(a)?, operand(b)?, operand(c)?])
        })
        .collect()
}

/// What every body of a model needs: the precomputed nodes, the parameter
/// positions, the roots of each body.
struct Plan {
    hoist: Vec<u32>,
    /// The shared factors of `precompute` and of the phases' functions
    /// (found once over every phase: a search costs about 4 M instructions
    /// for the launcher, more than most bodies, and searching per phase
    /// would save 5 of its 1,161 operations of A+S).
    sharing: [cse::Sharing; 2],
    hoisted: Vec<Id>,
    param_index: Vec<u32>,
    params: Vec<String>,
    specs: Vec<FnSpec>,
    roots: Vec<Vec<Id>>,
}

impl Plan {
    /// The phase functions of `m`, in emission order.
    fn specs_of(m: &GenModel) -> Vec<FnSpec> {
        let mut specs = Vec::new();
        for (k, ph) in m.phases.iter().enumerate() {
            for f in Function::ALL {
                specs.push(FnSpec {
                    phase: k,
                    function: f,
                    len: f.roots(ph).len(),
                });
            }
        }
        specs
    }

    fn new(cas: &Cas, m: &GenModel) -> Plan {
        Self::new_with(cas, m, |_| ()).0
    }

    /// The plan, and what `beside` computes from the roots of every body
    /// (body 0 `precompute`, body `k + 1` the function `specs[k]`) while the
    /// shared factors of the phases' functions, the longest part of the
    /// plan, are searched.
    fn new_with<R: Send>(
        cas: &Cas,
        m: &GenModel,
        beside: impl FnOnce(&[&[Id]]) -> R + Send,
    ) -> (Plan, R) {
        let mut specs = Vec::new();
        let mut roots = Vec::new();
        for (k, ph) in m.phases.iter().enumerate() {
            for f in Function::ALL {
                let r = f.roots(ph);
                specs.push(FnSpec {
                    phase: k,
                    function: f,
                    len: r.len(),
                });
                roots.push(r);
            }
        }
        let all: Vec<Id> = roots.iter().flatten().copied().collect();
        let (hoist, hoisted) = parameter_only(cas, &hoisting_roots(all.iter(), m));
        let syms: Vec<Option<u32>> = m
            .info
            .params
            .iter()
            .map(|p| cas.lookup_symbol(&p.name).map(|s| s.0))
            .collect();
        let len = syms.iter().flatten().map(|&s| s as usize + 1).max();
        let mut param_index = vec![NONE; len.unwrap_or(0)];
        for (k, s) in syms.iter().enumerate() {
            if let Some(s) = s {
                param_index[*s as usize] = k as u32;
            }
        }
        let (phases, (pre, beside)) = rayon::join(
            || cse::Sharing::new(cas, &hoist, &all),
            || {
                let pre = cse::Sharing::new(cas, &[], &hoisted);
                let bodies: Vec<&[Id]> = std::iter::once(hoisted.as_slice())
                    .chain(roots.iter().map(Vec::as_slice))
                    .collect();
                (pre, beside(&bodies))
            },
        );
        let plan = Plan {
            hoist,
            sharing: [pre, phases],
            hoisted,
            param_index,
            params: m.info.params.iter().map(|p| p.name.clone()).collect(),
            specs,
            roots,
        };
        (plan, beside)
    }

    /// The context of body `k` (0: `precompute`).
    fn context<'a>(&'a self, cas: &'a Cas, k: usize) -> Context<'a> {
        let sharing = &self.sharing[usize::from(k > 0)];
        Context {
            cas,
            sharing,
            param_index: &self.param_index,
        }
    }

    /// Body `k`: its roots, stores and hoisting.
    fn body(&self, k: usize, n: usize) -> (&[Id], BodyStores, &[u32]) {
        match k {
            0 => (
                &self.hoisted,
                BodyStores {
                    body: Body::Precompute,
                    n,
                },
                &[],
            ),
            _ => (
                &self.roots[k - 1],
                BodyStores {
                    body: Body::Phase(self.specs[k - 1].function),
                    n,
                },
                &self.hoist,
            ),
        }
    }

    fn tape(&self, cas: &Cas, k: usize, n: usize, sc: &mut cse::Scratch) -> (Tape, BodyStores) {
        let (roots, stores, hoist) = self.body(k, n);
        let tape = cse::build(self.context(cas, k), sc, hoist, roots);
        (tape, stores)
    }
}

/// The tapes of a model one function at a time: what every tape needs
/// (the precomputed values, the parameters' positions, the factors shared
/// across functions) made once, then the tape of any function when asked,
/// the same as [`tapes`] makes (it makes them all from this plan). A
/// caller that evaluates a few functions of a large model (a launch needs
/// 8 of the 13 of each phase, not the Jacobians, most of the operations)
/// pays only for those.
pub struct TapePlan {
    plan: Plan,
    n: usize,
    gravity: Vec<Option<[Operand; 3]>>,
}

impl std::fmt::Debug for TapePlan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TapePlan")
            .field("phases", &self.phases())
            .field("precomputed", &self.plan.hoisted.len())
            .finish_non_exhaustive()
    }
}

impl TapePlan {
    /// The plan of the tapes of `m`.
    pub fn new(cas: &Cas, m: &GenModel) -> TapePlan {
        let plan = Plan::new(cas, m);
        TapePlan {
            gravity: gravity_operands(cas, m, &plan.hoisted),
            plan,
            n: m.dim(),
        }
    }

    /// Number of phases (sets of equations).
    pub fn phases(&self) -> usize {
        self.plan.specs.len() / Function::ALL.len()
    }

    /// Body `k + 1` of the plan: the function `f` of `phase`.
    fn body(&self, phase: usize, f: Function) -> usize {
        let k = phase * Function::ALL.len() + f.index();
        debug_assert_eq!(self.plan.specs[k].function, f);
        k + 1
    }

    /// Number of outputs of `f` in `phase` (its tape's
    /// [`Tape::outputs`](crate::tape::Tape::outputs)).
    pub fn outputs(&self, phase: usize, f: Function) -> usize {
        self.plan.specs[self.body(phase, f) - 1].len
    }

    /// The tape of `precompute`. `cas` is the arena the plan was made
    /// from.
    pub fn precompute(&self, cas: &Cas) -> Tape {
        self.build(cas, 0)
    }

    /// The tape of `f` in `phase`. `cas` is the arena the plan was made
    /// from.
    pub fn tape(&self, cas: &Cas, phase: usize, f: Function) -> Tape {
        self.build(cas, self.body(phase, f))
    }

    fn build(&self, cas: &Cas, k: usize) -> Tape {
        cse::with_scratch(cas.len(), |sc| self.plan.tape(cas, k, self.n, sc).0)
    }

    /// The CAS node of each precomputed value (see
    /// [`ModelTapes::precomputed`]).
    pub fn precomputed(&self) -> &[Id] {
        &self.plan.hoisted
    }

    /// Where each set's gravity direction is found (see
    /// [`ModelTapes::gravity`]).
    pub fn gravity(&self) -> &[Option<[Operand; 3]>] {
        &self.gravity
    }
}

/// The tapes of every function of a model (what [`emit_model`] writes as
/// Rust, without the text), in parallel.
pub fn tapes(cas: &Cas, m: &GenModel) -> ModelTapes {
    use rayon::prelude::*;
    let plan = TapePlan::new(cas, m);
    let bodies = plan.plan.specs.len() + 1;
    let mut all: Vec<Tape> = (0..bodies)
        .into_par_iter()
        .map(|k| plan.build(cas, k))
        .collect();
    let rest = all.split_off(1);
    let precompute = all.pop().unwrap_or_default();
    let mut phases = vec![Vec::new(); m.phases.len()];
    for (spec, t) in plan.plan.specs.iter().zip(rest) {
        phases[spec.phase].push(t);
    }
    ModelTapes {
        precompute,
        phases,
        gravity: plan.gravity.clone(),
        precomputed: plan.plan.hoisted.clone(),
    }
}

/// Emits the module of one model with the default options; returns the
/// formatted source and the operation counts.
pub fn emit_model(cas: &Cas, m: &GenModel) -> (String, Stats) {
    emit_model_with(cas, m, &EmitOptions::default())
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

/// Emits the module of one model; returns the formatted source and the
/// operation counts.
///
/// The bodies are independent of each other and of the items around them,
/// so they are made and written in parallel (rayon), while the items are
/// formatted; the output does not depend on the number of threads.
pub fn emit_model_with(cas: &Cas, m: &GenModel, opts: &EmitOptions) -> (String, Stats) {
    use rayon::prelude::*;

    // The operation counts without CSE need no plan: they are counted
    // while the shared factors are searched.
    let tree_ops = |bodies: &[&[Id]]| {
        let costs = count::cost_table(cas);
        (bodies.par_iter())
            .map(|roots| cse::with_scratch(cas.len(), |sc| sc.tree_ops(cas, &costs, roots)))
            .collect::<Vec<OpCounts>>()
    };
    let ((plan, befores), formatted) = rayon::join(
        || Plan::new_with(cas, m, tree_ops),
        // The items need only the number of precomputed values, found
        // again here (cheap) so that they are written while the plan is
        // made.
        || {
            let roots: Vec<Id> = (m.phases.iter())
                .flat_map(|ph| Function::ALL.into_iter().flat_map(move |f| f.roots(ph)))
                .collect();
            let hoisted = parameter_only(cas, &hoisting_roots(roots.iter(), m)).1;
            let gravity = gravity_operands(cas, m, &hoisted);
            items::items(m, hoisted.len(), &Plan::specs_of(m), &gravity)
        },
    );
    let n = m.dim();
    let n_pre = plan.hoisted.len();
    let budget = opts.piece_ops as f64;

    let written = (0..plan.specs.len() + 1)
        .into_par_iter()
        .map(|k| {
            let before = befores[k];
            let (tape, stores) = cse::with_scratch(cas.len(), |sc| plan.tape(cas, k, n, sc));
            let after = OpCounts::of(&tape.instrs);
            let names = render::names_of(&tape);
            let r = Render {
                instrs: &tape.instrs,
                names: &names,
                params: &plan.params,
            };
            let indent = stores.indent();
            let mut text = String::with_capacity(48 * tape.stmts.len());
            if k == 0 {
                let _ = writeln!(text, "    let mut pre = [0.0; {n_pre}];");
            }
            render::statements(&r, &tape, (0, tape.stmts.len()), &stores, indent, &mut text);
            if k == 0 {
                text.push_str("    pre\n");
            }
            let split = (k > 0 && !stores.tail())
                .then(|| {
                    let spec = &plan.specs[k - 1];
                    let (params, call) = items::fn_params(spec.function, n, n_pre, spec.len, true);
                    pieces::split(
                        &tape,
                        after.total(),
                        &r,
                        &stores,
                        budget,
                        spec.function.name(),
                        &params,
                        call,
                    )
                })
                .flatten();
            (before, after, text, split)
        })
        .collect::<Vec<_>>();

    let mut stats = Stats::default();
    let mut bodies = Bodies {
        texts: Vec::with_capacity(written.len()),
        items: Vec::with_capacity(written.len()),
    };
    for (k, (before, after, text, split)) in written.into_iter().enumerate() {
        let (phase, function) = match k {
            0 => ("-".to_string(), None),
            _ => (
                m.phases[plan.specs[k - 1].phase].name.clone(),
                Some(plan.specs[k - 1].function),
            ),
        };
        let (pieces, slots) = split.as_ref().map_or((1, 0), |s| (s.pieces, s.slots));
        stats.functions.push(FunctionStats {
            phase,
            function,
            before,
            after,
            pieces,
            slots,
        });
        match split {
            Some(s) => {
                bodies.texts.push(s.calls);
                bodies.items.push(s.items);
            }
            None => {
                bodies.texts.push(text);
                bodies.items.push(String::new());
            }
        }
    }
    let mut out = String::new();
    let _ = writeln!(
        out,
        "// @generated by codegen from {}. Do not edit.",
        m.info.source
    );
    let _ = writeln!(out, "//");
    let _ = writeln!(
        out,
        "// Model `{}`: {} coordinates, {} phases.",
        m.info.name,
        n,
        m.info.phases.len()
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cas::SymKind;

    fn lowered(name: &str) -> crate::lower::Lowered {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../model-spec")
            .join(format!("{name}.toml"));
        let text = std::fs::read_to_string(path).expect("spec");
        let spec = crate::spec::parse(&text, name).expect("parses");
        crate::lower::lower(&spec, name).expect("lowers")
    }

    const SPECS: [&str; 5] = [
        "launcher",
        "pendulum",
        "spring_mass_damper",
        "double_pendulum",
        "cart_pole",
    ];

    /// Operations of `roots` (over the parameters `params`) before and
    /// after CSE, and the written body.
    fn counts(cas: &Cas, params: &[&str], roots: &[Id]) -> (OpCounts, OpCounts, String) {
        let (before, tape, text) = body(cas, params, roots);
        (before, OpCounts::of(&tape.instrs), text)
    }

    /// The operations of `roots` (over the parameters `params`) before
    /// CSE, and the tape and text of their body (storing into `out`).
    fn body(cas: &Cas, params: &[&str], roots: &[Id]) -> (OpCounts, Tape, String) {
        let mut param_index = vec![NONE; 64];
        for (k, p) in params.iter().enumerate() {
            param_index[cas.lookup_symbol(p).expect("symbol").0 as usize] = k as u32;
        }
        let sharing = cse::Sharing::default();
        let cx = Context {
            cas,
            sharing: &sharing,
            param_index: &param_index,
        };
        let costs = count::cost_table(cas);
        let stores = BodyStores {
            body: Body::Phase(Function::Outputs),
            n: 1,
        };
        cse::with_scratch(cas.len(), |sc| {
            let before = sc.tree_ops(cas, &costs, roots);
            let tape = cse::build(cx, sc, &[], roots);
            let names = render::names_of(&tape);
            let r = Render {
                instrs: &tape.instrs,
                names: &names,
                params: &names_of_params(params),
            };
            let mut text = String::new();
            render::statements(&r, &tape, (0, tape.stmts.len()), &stores, 8, &mut text);
            (before, tape, text)
        })
    }

    /// The same expressions over parameters named `a`, `b` or with names of
    /// 40 letters: the same statements, the same instructions (only the
    /// layout of the text differs). Which values are named depends on the
    /// expressions alone: a subexpression used twice (`a b`) is a `let`;
    /// one used once is inline, however long its text (a sine of a sum).
    #[test]
    fn names_depend_on_the_expressions_not_on_their_text() {
        let mut bodies = Vec::new();
        for long in [false, true] {
            let mut cas = Cas::new();
            let names: Vec<String> = ["a", "b"]
                .iter()
                .map(|n| {
                    if long {
                        format!("{n}_{}", "x".repeat(38))
                    } else {
                        n.to_string()
                    }
                })
                .collect();
            let [a, b] = [0, 1].map(|k| {
                let s = cas.symbol(&names[k], SymKind::Param);
                cas.sym(s)
            });
            let [q0, q1] = [0, 1].map(|i| {
                let s = cas.symbol(&format!("q{i}"), SymKind::Coord(i));
                cas.sym(s)
            });
            let ab = cas.mul(a, b);
            let aq = cas.mul(a, q0);
            let s = cas.add(ab, aq);
            let sn = cas.sin(s);
            let r0 = cas.mul(sn, q1);
            let r1 = cas.add(ab, q1);
            let refs: Vec<&str> = names.iter().map(String::as_str).collect();
            let (_, tape, text) = body(&cas, &refs, &[r0, r1]);
            bodies.push((tape, text));
        }
        let [(short, short_text), (long, long_text)] = &bodies[..] else {
            unreachable!()
        };
        assert_eq!(short, long, "{short_text}\n{long_text}");
        assert_eq!(short_text.matches("let ").count(), 1, "{short_text}");
        assert!(short_text.contains(" = p.a * p.b;"), "{short_text}");
        assert!(short_text.contains(" + p.a * q[0]).sin()"), "{short_text}");
        assert_eq!(long_text.matches("let ").count(), 1, "{long_text}");
        assert!(long_text.contains(" * q[0]).sin()"), "{long_text}");
        // Three statements, one broken over two lines by prettyplease.
        assert_eq!(long_text.lines().count(), 4, "{long_text}");
    }

    /// A statement computes at most [`cse::MAX_OPS`] operations: a long sum
    /// is cut into partial results that continue its chain, in its order.
    #[test]
    fn a_statement_computes_a_few_operations_at_most() {
        let mut cas = Cas::new();
        let q: Vec<Id> = (0..4)
            .map(|i| {
                let s = cas.symbol(&format!("q{i}"), SymKind::Coord(i));
                cas.sym(s)
            })
            .collect();
        let terms: Vec<Id> = (0..40)
            .map(|k| {
                let c = cas.num(k as f64 + 2.0);
                let s = cas.sin(q[k % 4]);
                let p = cas.powi(q[(k + 1) % 4], (k % 5 + 2) as i32);
                cas.product(&[c, s, p])
            })
            .collect();
        let sum = cas.sum(&terms);
        let (_, tape, text) = body(&cas, &[], &[sum]);
        assert!(tape.stmts.len() > 10, "{text}");
        for k in 0..tape.stmts.len() {
            let n = tape.stmt_instrs(k).len();
            assert!(
                n as u32 <= cse::MAX_OPS,
                "statement {k}: {n} operations\n{text}"
            );
        }
        // Partial results `x<id>_<k>`, each the next run of the chain: the
        // value is that of the terms added left to right.
        assert!(text.contains("_0 = "), "{text}");
        let q: Vec<f64> = vec![0.3, -1.1, 0.7, 2.0];
        let inputs = crate::tape::Inputs {
            params: &[],
            pre: &[],
            t: 0.0,
            q: &q,
            qd: &[],
        };
        let eval = |tape: &Tape| {
            let mut out = [0.0];
            tape.eval(&inputs, &mut Vec::new(), &mut out);
            out[0]
        };
        let Node::Add(ts) = cas.node(sum).clone() else {
            panic!("a sum")
        };
        let mut chain = 0.0;
        for (k, &t) in ts.iter().enumerate() {
            let term = eval(&body(&cas, &[], &[t]).1);
            chain = if k == 0 { term } else { chain + term };
        }
        assert_eq!(eval(&tape).to_bits(), chain.to_bits(), "{text}");
    }

    fn names_of_params(params: &[&str]) -> Vec<String> {
        params.iter().map(|p| p.to_string()).collect()
    }

    #[test]
    fn divisions_are_counted_where_they_are_written() {
        let mut cas = Cas::new();
        let [a, b, c] = ["a", "b", "c"].map(|n| {
            let s = cas.symbol(n, SymKind::Param);
            cas.sym(s)
        });
        let ps = ["a", "b", "c"];
        // a * b / c: one multiplication, one division.
        let ab = cas.mul(a, b);
        let abc = cas.div(ab, c);
        let (before, after, text) = counts(&cas, &ps, &[abc]);
        assert!(text.contains("p.a * p.b / p.c"), "{text}");
        assert_eq!((before.muls, before.divs), (1.0, 1.0));
        assert_eq!((after.muls, after.divs), (1.0, 1.0));
        // 1 / c alone: one division; c^-0.5 alone: a square root and a division.
        let one = cas.num(1.0);
        let r = cas.div(one, c);
        let mh = cas.num(-0.5);
        let rs = cas.pow(c, mh);
        let (before, after, text) = counts(&cas, &ps, &[r, rs]);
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
        let (before, after, text) = counts(&cas, &ps, &[ac, bc]);
        assert_eq!((before.muls, before.divs), (0.0, 2.0), "{text}");
        assert_eq!((after.muls, after.divs), (2.0, 1.0), "{text}");
    }

    /// Without sharing and without parameters, the tape performs exactly
    /// the operations of the trees: the two counts agree.
    #[test]
    fn a_tree_costs_what_its_tape_costs() {
        let mut cas = Cas::new();
        let [x, y, z] = [0, 1, 2].map(|i| {
            let s = cas.symbol(&format!("q{i}"), SymKind::Coord(i));
            cas.sym(s)
        });
        let m3 = cas.num(-3.0);
        let two = cas.num(2.0);
        let half = cas.num(-0.5);
        let sx = cas.sin(x);
        let y2 = cas.pow(y, two);
        let zh = cas.pow(z, half);
        let p = cas.product(&[m3, sx, y2, zh]);
        let cy = cas.cos(y);
        let e = cas.sum(&[p, cy, m3]);
        let at = cas.atan2(e, x);
        let mx = cas.max(at, y);
        let (before, after, text) = counts(&cas, &[], &[mx]);
        assert_eq!(before, after, "{text}");
        assert_eq!(after.total(), 11.0, "{text}");
    }

    #[test]
    fn calls_are_counted_by_function() {
        for name in SPECS {
            let lw = lowered(name);
            let (_, stats) = emit_model(&lw.cas, &lw.model);
            for f in &stats.functions {
                for c in [f.before, f.after] {
                    let sum: f64 = c.calls_by_function.iter().sum();
                    assert_eq!(sum, c.calls, "{name} {} {}", f.phase, f.name());
                }
            }
            if name == "pendulum" {
                // V = -m g l cos(theta); S = -m g l sin(theta) - c theta'.
                let get = |func: Function| {
                    stats
                        .functions
                        .iter()
                        .find(|f| f.function == Some(func))
                        .map(|f| f.after.calls_text())
                };
                assert_eq!(get(Function::Rhs).as_deref(), Some("sin 1"));
                assert_eq!(get(Function::PotentialEnergy).as_deref(), Some("cos 1"));
                assert_eq!(get(Function::MassMatrix).as_deref(), Some("-"));
            }
        }
    }

    /// The counts of the statistics are those of the tapes that
    /// [`tapes`] gives.
    #[test]
    fn statistics_count_the_tapes() {
        for name in SPECS {
            let lw = lowered(name);
            let (_, stats) = emit_model(&lw.cas, &lw.model);
            let t = tapes(&lw.cas, &lw.model);
            let mut all = vec![&t.precompute];
            all.extend(t.phases.iter().flatten());
            assert_eq!(all.len(), stats.functions.len());
            for (tape, f) in all.into_iter().zip(&stats.functions) {
                assert_eq!(OpCounts::of(&tape.instrs), f.after, "{name} {}", f.name());
            }
        }
    }
}

//! From CAS nodes to tapes: common subexpression elimination and the
//! statements of one body.
//!
//! The nodes a body needs are visited in id order, children first. A node
//! used more than once gets a `let`; a node used once is written inline in
//! its one use, unless its text would be long (more than [`INLINE_MAX`]
//! columns), when it gets a `let` too. Every statement's line is kept under
//! [`LINE_WIDTH`] columns, below prettyplease's margin, so that formatting
//! the output changes nothing: a line that would be too long gets its
//! longest inline part bound to a name first (repeatedly), and a sum or
//! product of names still too long is split into partial results that
//! continue its left-to-right chain.
//!
//! How a node becomes instructions is decided here, once: a sum of terms
//! is the chain `t0 ± t1 ± t2 ...`, a term with a negative coefficient
//! subtracted; a product multiplies its numerator factors left to right
//! and divides once by the product of its denominators (powers with a
//! negative exponent); a `-1` coefficient is a negation, written in front
//! of the product or of its first factor where the product opens a sum.
//! These are the operations Rust performs for the text the renderer writes
//! of them. A product whose factors are shared with other products
//! ([`Sharing`], found once per model by [`super::share`]) multiplies the
//! shared pair's value, made as a `let` where a body first needs it.
//!
//! Each node's instructions are made once, in an arena, and reused where
//! the node is written inline; at the end the instructions of each
//! statement are copied out of the arena in order, so the tape holds
//! exactly what the statements compute.

use crate::cas::{Cas, Id, Node, SymKind};
use rustc_hash::FxHashMap;

use crate::tape::{Bind, Instr, Op, Operand, Power, Prec, Stmt, Tape};

use super::count::is_reciprocal;
use super::render::{digits, Name, Render};
use super::share::{self, Key};

/// Width of emitted body lines at most, indentation included: below
/// prettyplease's margin (89 columns), so that it would keep each on one line.
pub(crate) const LINE_WIDTH: usize = 86;

/// Longest expression written inline in another; a longer one gets a name.
pub(crate) const INLINE_MAX: usize = 48;

/// No entry.
pub(crate) const NONE: u32 = u32::MAX;

/// Per-node working arrays of one model's emission, reused by every body:
/// an entry is valid for the body whose stamp it carries.
#[derive(Default)]
pub(crate) struct Scratch {
    mark: Vec<u32>,
    uses: Vec<u32>,
    /// Stamp: the node's instructions (standing alone) are made, their
    /// value in `frag`, made when `binds` was `frag_binds`.
    has_frag: Vec<u32>,
    frag: Vec<Operand>,
    frag_binds: Vec<u32>,
    /// Stamp: the node is bound (a `let`), its value in `value`.
    bound: Vec<u32>,
    value: Vec<Operand>,
    /// Stamp: the node's inline text length is in `len`, measured when it
    /// was visited.
    has_len: Vec<u32>,
    len: Vec<u32>,
    /// Occurrence counts for the tree counts.
    pub occ: Vec<f64>,
    stamp: u32,
    stack: Vec<Id>,
}

thread_local! {
    static SCRATCH: std::cell::RefCell<Scratch> = std::cell::RefCell::new(Scratch::default());
}

/// Runs `f` with this thread's scratch arrays, grown to `n` nodes. Stamps
/// only increase, so entries left by earlier bodies (of any arena) are
/// stale by construction.
pub(crate) fn with_scratch<R>(n: usize, f: impl FnOnce(&mut Scratch) -> R) -> R {
    SCRATCH.with(|cell| {
        let mut sc = cell.borrow_mut();
        if sc.mark.len() < n {
            sc.mark.resize(n, 0);
            sc.uses.resize(n, 0);
            sc.has_frag.resize(n, 0);
            sc.frag.resize(n, Operand::Time);
            sc.frag_binds.resize(n, 0);
            sc.bound.resize(n, 0);
            sc.value.resize(n, Operand::Time);
            sc.has_len.resize(n, 0);
            sc.len.resize(n, 0);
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
    fn collect(&mut self, cas: &Cas, roots: &[Id], hoist: &[u32]) -> (u32, Vec<Id>) {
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
            if hoisted(hoist, n).is_some() {
                continue;
            }
            cas.each_child(n, |c| stack.push(c));
        }
        self.stack = stack;
        // Increasing id order: a scan of the marks where the nodes are a
        // good part of the arena, else a sort (the same list either way).
        if out.len() * 8 >= cas.len() {
            out.clear();
            let mark = &self.mark[..cas.len()];
            out.extend(
                (mark.iter().enumerate())
                    .filter_map(|(i, &m)| (m == stamp).then_some(Id(i as u32))),
            );
        } else {
            out.sort_unstable();
        }
        (stamp, out)
    }
}

impl Scratch {
    /// The tree operations of `roots` ([`super::count::tree_ops`]), with
    /// this scratch's working arrays.
    pub(crate) fn tree_ops(
        &mut self,
        cas: &Cas,
        costs: &[super::count::OpCounts],
        roots: &[Id],
    ) -> super::count::OpCounts {
        let (_, full) = self.collect(cas, roots, &[]);
        super::count::tree_ops(cas, costs, roots, &full, &mut self.occ)
    }
}

/// The slot of a precomputed node in the model's `c` array.
fn hoisted(hoist: &[u32], id: Id) -> Option<u32> {
    match hoist.get(id.index()) {
        Some(&k) if k != NONE => Some(k),
        _ => None,
    }
}

/// The inputs of the tapes of one model: the arena, which parameter each
/// parameter symbol is, the shared factors of products.
#[derive(Clone, Copy)]
pub(crate) struct Context<'a> {
    pub cas: &'a Cas,
    pub sharing: &'a Sharing,
    /// Dense by symbol index: the parameter's position or [`NONE`].
    pub param_index: &'a [u32],
    /// Parameter names, in spec order.
    pub params: &'a [String],
}

/// The magnitude of a signed term of a sum (see [`Builder::signed`]).
#[derive(Clone, Copy)]
enum Mag {
    /// A node written as it is.
    Node(Id),
    /// A positive number.
    Num(f64),
    /// The factors of a product without its sign.
    Product(Id),
}

/// How a factor of a product is written.
#[derive(Debug, Clone, Copy)]
enum Factor {
    /// The `-1` coefficient: only a sign.
    Skip,
    /// A negative coefficient, written as its magnitude.
    Abs(f64),
    /// A numerator factor.
    Num(Id),
    /// A denominator `base ^ exponent` (exponent positive).
    Den(Id, f64),
    /// A factor shared with other products ([`super::share`]).
    Pair(u32),
}

/// The products of a model whose factors are shared with others
/// ([`share`]): each one's numerator factors, `factors[range]`; the pairs,
/// named `x<base + k>` (past every node id).
#[derive(Debug, Default)]
pub(crate) struct Sharing {
    products: FxHashMap<Id, (u32, u32)>,
    factors: Vec<Factor>,
    pairs: Vec<(Factor, Factor)>,
    base: u32,
}

impl Sharing {
    /// The common factors of the products reachable from `roots`, not
    /// descending into precomputed nodes. Found once per model: a pair that
    /// a body uses once is a `let` read once there, which costs what the
    /// multiplication inline costs. A product with a reciprocal factor that
    /// is not precomputed is left as it is: whether that factor is written
    /// as a denominator depends on the body.
    pub(crate) fn new(cas: &Cas, hoist: &[u32], roots: &[Id]) -> Sharing {
        let mut seen = vec![false; cas.len()];
        let mut stack: Vec<Id> = roots.to_vec();
        let mut muls = Vec::new();
        while let Some(n) = stack.pop() {
            if std::mem::replace(&mut seen[n.index()], true) || hoisted(hoist, n).is_some() {
                continue;
            }
            if matches!(cas.node(n), Node::Mul(_)) {
                muls.push(n);
            }
            cas.each_child(n, |c| stack.push(c));
        }
        muls.sort_unstable();
        let mut ids = Vec::new();
        let mut keys: Vec<Key> = Vec::new();
        let mut ends: Vec<u32> = Vec::new();
        for id in muls {
            let Node::Mul(fs) = cas.node(id) else {
                continue;
            };
            let stable =
                (fs.iter()).all(|&f| !is_reciprocal(cas, f) || hoisted(hoist, f).is_some());
            if !stable {
                continue;
            }
            let start = keys.len();
            keys.extend((fs.iter()).filter_map(|&f| match cas.as_const(f) {
                Some(-1.0) => None,
                Some(v) => Some(Key::Num(v.abs().to_bits())),
                None => Some(Key::Node(f.0)),
            }));
            if keys.len() - start >= 2 {
                ids.push(id);
                ends.push(keys.len() as u32);
            } else {
                keys.truncate(start);
            }
        }
        let shared = share::share(&keys, &ends);
        let factor = |k: Key| match k {
            Key::Node(f) => Factor::Num(Id(f)),
            Key::Num(b) => Factor::Abs(f64::from_bits(b)),
            Key::Pair(v) => Factor::Pair(v),
        };
        let mut out = Sharing {
            pairs: (shared.pairs.iter())
                .map(|&(a, b)| (factor(a), factor(b)))
                .collect(),
            base: cas.len() as u32,
            ..Sharing::default()
        };
        for (p, id) in ids.into_iter().enumerate() {
            let keys = shared.product(p);
            if keys.iter().any(|k| matches!(k, Key::Pair(_))) {
                let a = out.factors.len() as u32;
                out.factors.extend(keys.iter().map(|&k| factor(k)));
                out.products.insert(id, (a, out.factors.len() as u32));
            }
        }
        out
    }
}

/// Builds the tape of one body.
struct Builder<'a> {
    cx: Context<'a>,
    hoist: &'a [u32],
    sc: &'a mut Scratch,
    stamp: u32,
    indent: usize,
    /// Every instruction made, also those no statement uses in the end
    /// (a node measured standing alone and then written as a term of a
    /// sum): the statements' instructions are copied out of it.
    arena: Vec<Instr>,
    names: Vec<Name>,
    /// Per instruction: the node whose value (standing alone) it is, or
    /// [`NONE`].
    slot_node: Vec<u32>,
    /// The statements, over the arena.
    stmts: Vec<(Operand, Bind)>,
    /// Nodes bound so far.
    binds: u32,
    /// The value of each shared pair, once made in this body.
    pair_value: Vec<Option<Operand>>,
    outputs: usize,
    buf: String,
}

/// The tape of the body computing `roots`, stored as `prefix(k)` says
/// (`tail`: the one root is the value of the body) at `indent`; nodes
/// with a slot in `hoist` are precomputed values.
pub(crate) fn build(
    cx: Context<'_>,
    sc: &mut Scratch,
    hoist: &[u32],
    roots: &[Id],
    prefix: &dyn Fn(usize) -> usize,
    tail: bool,
    indent: usize,
) -> Tape {
    let cas = cx.cas;
    let (stamp, order) = sc.collect(cas, roots, hoist);
    for &id in &order {
        if hoisted(hoist, id).is_some() {
            continue;
        }
        let uses = &mut sc.uses;
        cas.each_child(id, |c| uses[c.index()] += 1);
    }
    for &r in roots {
        sc.uses[r.index()] += 1;
    }
    let mut b = Builder {
        cx,
        hoist,
        sc,
        stamp,
        indent,
        arena: Vec::with_capacity(4 * order.len()),
        names: Vec::with_capacity(4 * order.len()),
        slot_node: Vec::with_capacity(4 * order.len()),
        stmts: Vec::with_capacity(order.len() + roots.len()),
        binds: 0,
        pair_value: vec![None; cx.sharing.pairs.len()],
        outputs: roots.len(),
        buf: String::with_capacity(128),
    };
    for &id in &order {
        if b.is_atomic(id) {
            continue;
        }
        let negation = matches!(cas.node(id), Node::Mul(fs) if fs.len() == 2
            && fs.iter().any(|&f| cas.is_const(f, -1.0))
            && fs.iter().all(|&f| matches!(cas.node(f), Node::Const(_) | Node::Sym(_))));
        if negation || b.sc.uses[id.index()] < 2 {
            // Written inline in its one use; a long one gets a name.
            let len = b.measure(id);
            b.sc.len[id.index()] = len as u32;
            b.sc.has_len[id.index()] = stamp;
            if len > INLINE_MAX && !negation {
                b.emit_let(id);
            }
            continue;
        }
        b.emit_let(id);
    }
    for (k, &r) in roots.iter().enumerate() {
        b.emit_store(k, prefix(k), r, tail);
    }
    b.finish()
}

impl<'a> Builder<'a> {
    fn cas(&self) -> &'a Cas {
        self.cx.cas
    }

    fn is_bound(&self, id: Id) -> bool {
        self.sc.bound[id.index()] == self.stamp
    }

    /// A name (a bound `let` or a precomputed value).
    fn is_named(&self, id: Id) -> bool {
        self.is_bound(id) || hoisted(self.hoist, id).is_some()
    }

    /// A name or a leaf.
    fn is_atomic(&self, id: Id) -> bool {
        self.is_named(id) || matches!(self.cas().node(id), Node::Const(_) | Node::Sym(_))
    }

    fn push(&mut self, op: Op, a: Operand, b: Operand, c: Operand) -> Operand {
        let k = self.arena.len() as u32;
        self.arena.push(Instr {
            op,
            args: [a, b, c],
        });
        self.names.push(Name::Inline);
        self.slot_node.push(NONE);
        Operand::Slot(k)
    }

    fn un(&mut self, op: Op, a: Operand) -> Operand {
        self.push(op, a, Operand::Const(0.0), Operand::Const(0.0))
    }

    fn bin(&mut self, op: Op, a: Operand, b: Operand) -> Operand {
        self.push(op, a, b, Operand::Const(0.0))
    }

    /// `-x`; the negation of a literal is the negative literal.
    fn neg(&mut self, x: Operand) -> Operand {
        match x {
            Operand::Const(v) => Operand::Const(-v),
            x => self.un(Op::Neg, x),
        }
    }

    fn render(&self) -> Render<'_> {
        Render {
            instrs: &self.arena,
            names: &self.names,
            params: self.cx.params,
        }
    }

    /// The length of `o` written at strength `min`.
    fn text_len(&mut self, o: Operand, min: Prec) -> usize {
        let mut buf = std::mem::take(&mut self.buf);
        let (sc, stamp, slot_node) = (&*self.sc, self.stamp, &self.slot_node);
        let known = |k: u32| {
            let c = slot_node[k as usize];
            (c != NONE && sc.has_len[c as usize] == stamp).then(|| sc.len[c as usize] as usize)
        };
        let len = self.render().len(&mut buf, o, min, &known);
        self.buf = buf;
        len
    }

    /// The length of the text of `id` written now, inline. The nodes
    /// inline in it that were measured before count with the length they
    /// had then.
    fn measure(&mut self, id: Id) -> usize {
        let v = self.own(id);
        self.text_len(v, Prec::Sum)
    }

    /// The length of the text of `id`: as measured when it was visited if
    /// it was (a name bound since does not shorten it), else now.
    fn len_of(&mut self, id: Id) -> usize {
        if self.sc.has_len[id.index()] == self.stamp {
            self.sc.len[id.index()] as usize
        } else {
            self.measure(id)
        }
    }

    /// Closes a statement.
    fn commit(&mut self, value: Operand, bind: Bind) {
        if let Operand::Slot(k) = value {
            match bind {
                Bind::Let(id) => self.names[k as usize] = Name::Node(id),
                Bind::Part(id, j) => self.names[k as usize] = Name::Part(id, j),
                Bind::Store(_) => {}
            }
        }
        self.stmts.push((value, bind));
    }

    fn bind(&mut self, id: Id, value: Operand) {
        self.sc.bound[id.index()] = self.stamp;
        self.sc.value[id.index()] = value;
        self.binds += 1;
    }

    /// The value of `id` standing alone, for the statement that names it:
    /// its instructions made before, unless a name was bound since (which
    /// may be one of its children, now written by name), when its own
    /// operation is made again over its children.
    fn own(&mut self, id: Id) -> Operand {
        let i = id.index();
        if self.sc.has_frag[i] == self.stamp && self.sc.frag_binds[i] == self.binds {
            return self.sc.frag[i];
        }
        self.lower_fresh(id)
    }

    /// The tape: the instructions of each statement copied out of the
    /// arena in order (children first, in the order of the operands), the
    /// ones no statement reads left behind.
    fn finish(self) -> Tape {
        let mut map = vec![NONE; self.arena.len()];
        let mut tape = Tape {
            instrs: Vec::with_capacity(self.arena.len()),
            stmts: Vec::with_capacity(self.stmts.len()),
            outputs: self.outputs,
        };
        let mut stack: Vec<(u32, bool)> = Vec::new();
        for &(value, bind) in &self.stmts {
            let value = match value {
                Operand::Slot(k) => {
                    // Post-order without recursion: a slot is pushed again
                    // once its operands are copied.
                    stack.push((k, false));
                    while let Some((k, ready)) = stack.pop() {
                        if map[k as usize] != NONE {
                            continue;
                        }
                        let ins = self.arena[k as usize];
                        if !ready {
                            stack.push((k, true));
                            for o in ins.operands().iter().rev() {
                                if let Operand::Slot(j) = *o {
                                    stack.push((j, false));
                                }
                            }
                            continue;
                        }
                        let mut args = ins.args;
                        for o in args.iter_mut().take(ins.op.arity()) {
                            if let Operand::Slot(j) = *o {
                                *o = Operand::Slot(map[j as usize]);
                            }
                        }
                        map[k as usize] = tape.instrs.len() as u32;
                        tape.instrs.push(Instr { op: ins.op, args });
                    }
                    Operand::Slot(map[k as usize])
                }
                v => v,
            };
            tape.stmts.push(Stmt {
                end: tape.instrs.len() as u32,
                value,
                bind,
            });
        }
        tape
    }

    /// The value of `id` as it is written where it stands alone: its name,
    /// or its instructions (made once), with its inline subexpressions.
    fn lower(&mut self, id: Id) -> Operand {
        if self.is_bound(id) {
            return self.sc.value[id.index()];
        }
        if let Some(k) = hoisted(self.hoist, id) {
            return Operand::Pre(k);
        }
        let i = id.index();
        if self.sc.has_frag[i] == self.stamp {
            return self.sc.frag[i];
        }
        self.lower_fresh(id)
    }

    /// Makes the instructions of `id` over its children's values.
    fn lower_fresh(&mut self, id: Id) -> Operand {
        let mark = self.arena.len();
        let v = self.lower_node(id);
        if let Operand::Slot(k) = v {
            if k as usize >= mark {
                self.slot_node[k as usize] = id.0;
            }
        }
        let i = id.index();
        self.sc.has_frag[i] = self.stamp;
        self.sc.frag[i] = v;
        self.sc.frag_binds[i] = self.binds;
        v
    }

    /// [`Builder::lower`] of a node that is not a name.
    fn lower_node(&mut self, id: Id) -> Operand {
        let cas = self.cx.cas;
        match cas.node(id) {
            Node::Const(b) => Operand::Const(f64::from_bits(*b)),
            Node::Sym(sym) => match cas.sym_kind(*sym) {
                SymKind::Param => match self.cx.param_index.get(sym.0 as usize) {
                    Some(&k) if k != NONE => Operand::Param(k),
                    _ => Operand::Const(f64::NAN),
                },
                SymKind::Coord(i) => Operand::Coord(i as u32),
                SymKind::Rate(i) => Operand::Rate(i as u32),
                SymKind::Time => Operand::Time,
                // Placeholders never reach emitted code; a NaN makes a
                // mistake visible instead of silently wrong.
                SymKind::Temp => Operand::Const(f64::NAN),
            },
            Node::Add(ts) => self.terms(ts, 0, ts.len(), None),
            Node::Mul(_) => {
                let (neg, _) = self.signed(id);
                let m = self.product(id, None, false);
                if neg {
                    self.neg(m)
                } else {
                    m
                }
            }
            Node::Pow(b, e) => match cas.as_const(*e) {
                Some(ev) if ev < 0.0 => {
                    let d = self.power(*b, -ev);
                    self.bin(Op::Div, Operand::Const(1.0), d)
                }
                Some(ev) => self.power(*b, ev),
                None => {
                    let x = self.lower(*b);
                    let y = self.lower(*e);
                    self.bin(Op::Powf, x, y)
                }
            },
            Node::Func(f, a) => {
                let x = self.lower(*a);
                self.un(Op::from(*f), x)
            }
            Node::Atan2(y, x) => self.binary(Op::Atan2, *y, *x),
            Node::Min(a, b) => self.binary(Op::Min, *a, *b),
            Node::Max(a, b) => self.binary(Op::Max, *a, *b),
            Node::IfPos(c, a, b) => {
                let (c, a, b) = (*c, *a, *b);
                let x = self.lower(c);
                let y = self.lower(a);
                let z = self.lower(b);
                self.push(Op::Select, x, y, z)
            }
        }
    }

    fn binary(&mut self, op: Op, a: Id, b: Id) -> Operand {
        let x = self.lower(a);
        let y = self.lower(b);
        self.bin(op, x, y)
    }

    /// `b ^ e` for a positive constant `e`.
    fn power(&mut self, b: Id, e: f64) -> Operand {
        let x = self.lower(b);
        match Power::of(e) {
            Power::Identity => x,
            Power::Sqrt => self.un(Op::Sqrt, x),
            Power::Powi(n) => self.un(Op::Powi(n), x),
            Power::Powf(e) => self.bin(Op::Powf, x, Operand::Const(e)),
        }
    }

    /// The terms `ts[from..to]` of a sum, continuing `acc` if given.
    fn terms(&mut self, ts: &[Id], from: usize, to: usize, acc: Option<Operand>) -> Operand {
        let mut acc = acc;
        for &t in &ts[from..to] {
            let (neg, m) = self.signed(t);
            let x = self.mag(m, neg && acc.is_none());
            acc = Some(match acc {
                None => x,
                Some(a) => self.bin(if neg { Op::Sub } else { Op::Add }, a, x),
            });
        }
        acc.unwrap_or(Operand::Const(0.0))
    }

    /// Splits `id` into a sign and a magnitude, so that a sum can write
    /// `a - b * c` instead of `a + -b * c`.
    fn signed(&self, id: Id) -> (bool, Mag) {
        if self.is_named(id) {
            return (false, Mag::Node(id));
        }
        let cas = self.cas();
        match cas.node(id) {
            Node::Const(b) if f64::from_bits(*b) < 0.0 => (true, Mag::Num(-f64::from_bits(*b))),
            Node::Mul(fs) => {
                let neg = fs
                    .iter()
                    .any(|&f| !self.is_named(f) && cas.as_const(f).is_some_and(|v| v < 0.0));
                (neg, Mag::Product(id))
            }
            _ => (false, Mag::Node(id)),
        }
    }

    /// A magnitude; `neg_first`: the term opens a sum with a minus sign,
    /// which Rust applies to its first factor.
    fn mag(&mut self, m: Mag, neg_first: bool) -> Operand {
        match m {
            Mag::Node(id) => {
                let x = self.lower(id);
                if neg_first {
                    self.neg(x)
                } else {
                    x
                }
            }
            Mag::Num(v) => Operand::Const(if neg_first { -v } else { v }),
            Mag::Product(id) => self.product(id, None, neg_first),
        }
    }

    /// How factor `f` of a product is written.
    fn factor_kind(&self, f: Id) -> Factor {
        if self.is_named(f) {
            return Factor::Num(f);
        }
        let cas = self.cas();
        match cas.node(f) {
            Node::Const(b) if f64::from_bits(*b) == -1.0 => Factor::Skip,
            Node::Const(b) if f64::from_bits(*b) < 0.0 => Factor::Abs(-f64::from_bits(*b)),
            Node::Pow(b, e) => match cas.as_const(*e) {
                Some(ev) if ev < 0.0 => Factor::Den(*b, -ev),
                _ => Factor::Num(f),
            },
            _ => Factor::Num(f),
        }
    }

    /// The factors of product `id`: the numerator factors (coefficients by
    /// their magnitude, shared pairs in their place), and whether it has
    /// denominators.
    fn numerators(&self, id: Id) -> (Vec<Factor>, bool) {
        let Node::Mul(fs) = self.cas().node(id) else {
            return (vec![Factor::Num(id)], false);
        };
        let den = fs
            .iter()
            .any(|&f| matches!(self.factor_kind(f), Factor::Den(..)));
        if let Some(&(a, b)) = self.cx.sharing.products.get(&id) {
            return (
                self.cx.sharing.factors[a as usize..b as usize].to_vec(),
                den,
            );
        }
        let mut num = Vec::with_capacity(fs.len());
        for &f in fs.iter() {
            match self.factor_kind(f) {
                Factor::Skip | Factor::Den(..) => {}
                k => num.push(k),
            }
        }
        (num, den)
    }

    /// The value of shared pair `v`: a `let` made where it is first used.
    fn pair(&mut self, v: u32) -> Operand {
        if let Some(o) = self.pair_value[v as usize] {
            return o;
        }
        let (a, b) = self.cx.sharing.pairs[v as usize];
        let x = self.factor(a);
        let y = self.factor(b);
        let s = self.bin(Op::Mul, x, y);
        self.commit(s, Bind::Let(self.cx.sharing.base + v));
        self.pair_value[v as usize] = Some(s);
        s
    }

    /// The operand of a numerator factor.
    fn factor(&mut self, k: Factor) -> Operand {
        match k {
            Factor::Abs(v) => Operand::Const(v),
            Factor::Num(f) => self.lower(f),
            Factor::Pair(v) => self.pair(v),
            Factor::Skip | Factor::Den(..) => Operand::Const(1.0),
        }
    }

    /// The numerator factors `num[from..to]` multiplied onto `acc` (if
    /// given); `neg_first` negates the first factor.
    fn multiply(
        &mut self,
        num: &[Factor],
        (from, to): (usize, usize),
        acc: Option<Operand>,
        neg_first: bool,
    ) -> Option<Operand> {
        let mut acc = acc;
        for &k in &num[from..to] {
            let mut x = self.factor(k);
            if acc.is_none() && neg_first {
                x = self.neg(x);
            }
            acc = Some(match acc {
                None => x,
                Some(a) => self.bin(Op::Mul, a, x),
            });
        }
        acc
    }

    /// The magnitude of product `id` (its factors without the sign);
    /// with `head`, the first `head.1` numerator factors are the value
    /// `head.0`.
    fn product(&mut self, id: Id, head: Option<(Operand, usize)>, neg_first: bool) -> Operand {
        let cas = self.cx.cas;
        let Node::Mul(fs) = cas.node(id) else {
            return self.lower(id);
        };
        let (mut acc, mut skip) = match head {
            Some((v, k)) => (Some(v), k),
            None => (None, 0),
        };
        let mut den = false;
        let shared = self.cx.sharing.products.get(&id).copied();
        let n = shared.map_or(fs.len(), |(a, b)| (b - a) as usize);
        for k in 0..n {
            let k = match shared {
                Some((a, _)) => self.cx.sharing.factors[a as usize + k],
                None => match self.factor_kind(fs[k]) {
                    Factor::Skip => continue,
                    Factor::Den(..) => {
                        den = true;
                        continue;
                    }
                    k => k,
                },
            };
            if skip > 0 {
                skip -= 1;
                continue;
            }
            let mut x = self.factor(k);
            if acc.is_none() && neg_first {
                x = self.neg(x);
            }
            acc = Some(match acc {
                None => x,
                Some(a) => self.bin(Op::Mul, a, x),
            });
        }
        if shared.is_some() {
            den = fs
                .iter()
                .any(|&f| matches!(self.factor_kind(f), Factor::Den(..)));
        }
        let mut acc = acc.unwrap_or(Operand::Const(if neg_first { -1.0 } else { 1.0 }));
        if den {
            let mut d: Option<Operand> = None;
            for &f in fs.iter() {
                if let Factor::Den(b, e) = self.factor_kind(f) {
                    let x = self.power(b, e);
                    d = Some(match d {
                        None => x,
                        Some(p) => self.bin(Op::Mul, p, x),
                    });
                }
            }
            if let Some(d) = d {
                acc = self.bin(Op::Div, acc, d);
            }
        }
        acc
    }

    /// The subexpressions written inline in `id`'s text, for binding when
    /// its line is too long.
    fn inline_parts(&self, id: Id) -> Vec<Id> {
        let mut parts = Vec::new();
        let cas = self.cas();
        let mut push = |c: Id| {
            if !self.is_atomic(c) {
                parts.push(c);
            }
        };
        match cas.node(id) {
            Node::Mul(fs) => {
                let sharing = self.cx.sharing;
                let shared = (sharing.products.get(&id))
                    .map(|&(a, b)| &sharing.factors[a as usize..b as usize]);
                for &f in fs.iter() {
                    match self.factor_kind(f) {
                        Factor::Den(b, _) => push(b),
                        Factor::Num(f) if shared.is_none() => push(f),
                        _ => {}
                    }
                }
                for &k in shared.unwrap_or(&[]) {
                    if let Factor::Num(f) = k {
                        push(f);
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

    /// `let x<id> = ...;`, binding first what keeps the line too long.
    fn emit_let(&mut self, id: Id) {
        let head = "let x".len() + digits(id.0) + " = ".len();
        loop {
            let len = self.indent + head + self.len_of(id) + 1;
            if len <= LINE_WIDTH {
                break;
            }
            // The longest inline part gets its own name.
            let mut best: Option<(usize, Id)> = None;
            for c in self.inline_parts(id) {
                let len = self.len_of(c);
                if best.is_none_or(|(l, _)| len > l) {
                    best = Some((len, c));
                }
            }
            match best {
                Some((_, c)) => self.emit_let(c),
                None => {
                    self.emit_split(id, head);
                    return;
                }
            }
        }
        let v = self.own(id);
        self.name(id, v);
    }

    /// Binds `id` to its value `v` with a `let`, unless `v` has a name
    /// already (a product that is one shared pair is that pair).
    fn name(&mut self, id: Id, v: Operand) {
        let named = matches!(v, Operand::Slot(k) if self.names[k as usize] != Name::Inline);
        if !named {
            self.commit(v, Bind::Let(id.0));
        }
        self.bind(id, v);
    }

    /// A sum or product of names too long for one line, as partial results
    /// `x<id>_<k>` over runs of its terms (factors) that fit.
    fn emit_split(&mut self, id: Id, head: usize) {
        let budget = LINE_WIDTH.saturating_sub(self.indent + head + 6);
        let cas = self.cx.cas;
        // The lengths of the items: each term with its sign, or each
        // numerator factor with ` * ` before all but the first.
        let mut items: Vec<usize> = Vec::new();
        let mut num: Vec<Factor> = Vec::new();
        match cas.node(id) {
            Node::Add(ts) => {
                for (k, &t) in ts.iter().enumerate() {
                    let (neg, m) = self.signed(t);
                    let x = self.mag(m, k == 0 && neg);
                    let len = self.text_len(x, if k == 0 { Prec::Sum } else { Prec::Prod });
                    items.push(len + if k == 0 { 0 } else { 3 });
                }
            }
            Node::Mul(_) => {
                num = self.numerators(id).0;
                for (k, &f) in num.iter().enumerate() {
                    let x = self.factor(f);
                    let len = self.text_len(x, Prec::Unary);
                    items.push(len + if k == 0 { 0 } else { 3 });
                }
            }
            _ => {
                // Not splittable: one long line.
                let v = self.own(id);
                self.name(id, v);
                return;
            }
        }
        // Partial results over runs of items that fit: `cuts` are the
        // item indices where a new line starts.
        let mut cuts = Vec::new();
        let mut cur = 0usize;
        for (k, &len) in items.iter().enumerate() {
            if cur > 0 && cur + len > budget {
                cuts.push(k);
                cur = "x".len() + digits(id.0) + "_".len() + digits(cuts.len() as u32 - 1);
            }
            cur += len;
        }
        let mut acc: Option<Operand> = None;
        let mut from = 0;
        for (part, &to) in cuts.iter().enumerate() {
            let v = match cas.node(id) {
                Node::Add(ts) => self.terms(ts, from, to, acc),
                _ => self
                    .multiply(&num, (from, to), acc, false)
                    .unwrap_or(Operand::Const(1.0)),
            };
            if !matches!(v, Operand::Slot(k) if self.names[k as usize] != Name::Inline) {
                self.commit(v, Bind::Part(id.0, part as u32));
            }
            acc = Some(v);
            from = to;
        }
        let v = match cas.node(id) {
            Node::Add(ts) => self.terms(ts, from, ts.len(), acc),
            _ => {
                let (neg, _) = self.signed(id);
                let m = self.product(id, acc.map(|a| (a, from)), false);
                if neg {
                    self.neg(m)
                } else {
                    m
                }
            }
        };
        self.name(id, v);
    }

    /// Stores root `k` (or returns it, `tail`), binding it first if the
    /// line would be too long.
    fn emit_store(&mut self, k: usize, prefix: usize, root: Id, tail: bool) {
        let len = self.indent + prefix + self.len_of(root) + usize::from(!tail);
        if len > LINE_WIDTH && !self.is_atomic(root) {
            self.emit_let(root);
        }
        let v = self.lower(root);
        self.commit(v, Bind::Store(k as u32));
    }
}

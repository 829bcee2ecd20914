//! Statements too long for one line, laid out by prettyplease.
//!
//! A statement is made here as the `syn` tree that parsing its text (as
//! [`Render`] writes it, with the same parentheses) gives, and prettyplease
//! lays it out in a function at the statement's indentation, as it lays
//! out the whole file. Building the tree directly costs a fraction of
//! writing the text and parsing it back.

use proc_macro2::{Ident, Literal, Span};
use syn::punctuated::Punctuated;
use syn::{
    BinOp, Block, Expr, ExprAssign, ExprBinary, ExprBlock, ExprField, ExprIf, ExprIndex, ExprLit,
    ExprMethodCall, ExprParen, ExprPath, ExprUnary, File, Item, ItemFn, ItemMod, Lit, LitFloat,
    Local, LocalInit, Member, Pat, PatIdent, Stmt, UnOp,
};

use crate::tape::{Bind, Instr, Operand, Prec, Syntax, Tape};

use super::render::{push_u32, write_float, Name, Render, Stores};

fn ident(name: &str) -> Ident {
    Ident::new(name, Span::call_site())
}

/// The identifier `x<id>` or `x<id>_<k>` of a named slot.
fn name_ident(name: Name) -> Ident {
    let mut s = String::with_capacity(12);
    s.push('x');
    match name {
        Name::Node(id) => push_u32(&mut s, id),
        Name::Part(id, k) => {
            push_u32(&mut s, id);
            s.push('_');
            push_u32(&mut s, k);
        }
        Name::Inline => unreachable!("an inline slot has no name"),
    }
    ident(&s)
}

fn path(name: Ident) -> Expr {
    Expr::Path(ExprPath {
        attrs: Vec::new(),
        qself: None,
        path: name.into(),
    })
}

/// `a::b` (`f64::NAN`).
fn path2(a: &str, b: &str) -> Expr {
    let mut p: syn::Path = ident(a).into();
    p.segments.push(ident(b).into());
    Expr::Path(ExprPath {
        attrs: Vec::new(),
        qself: None,
        path: p,
    })
}

/// An unsuffixed integer literal.
fn int(k: usize) -> Expr {
    Expr::Lit(ExprLit {
        attrs: Vec::new(),
        lit: Lit::new(Literal::usize_unsuffixed(k)),
    })
}

/// `base[k]`.
fn index(base: Expr, k: usize) -> Expr {
    Expr::Index(ExprIndex {
        attrs: Vec::new(),
        expr: Box::new(base),
        bracket_token: Default::default(),
        index: Box::new(int(k)),
    })
}

/// `name[k]`.
fn element(name: &str, k: u32) -> Expr {
    index(path(ident(name)), k as usize)
}

fn paren(e: Expr) -> Expr {
    Expr::Paren(ExprParen {
        attrs: Vec::new(),
        paren_token: Default::default(),
        expr: Box::new(e),
    })
}

/// The float literal of a finite non-negative `v` with `suffix`, as
/// [`write_float`] writes it.
fn float(v: f64, suffix: &str) -> Expr {
    let mut repr = String::with_capacity(24);
    write_float(&mut repr, v);
    repr.push_str(suffix);
    Expr::Lit(ExprLit {
        attrs: Vec::new(),
        lit: Lit::Float(LitFloat::new(&repr, Span::call_site())),
    })
}

fn neg(a: Expr) -> Expr {
    Expr::Unary(ExprUnary {
        attrs: Vec::new(),
        op: UnOp::Neg(Default::default()),
        expr: Box::new(a),
    })
}

/// A number as [`super::render::write_number`] writes it, with `suffix`
/// on a finite one.
fn number(v: f64, suffix: &str) -> Expr {
    if v.is_nan() {
        path2("f64", "NAN")
    } else if v.is_infinite() {
        path2("f64", if v > 0.0 { "INFINITY" } else { "NEG_INFINITY" })
    } else if v < 0.0 {
        neg(float(-v, suffix))
    } else {
        float(v, suffix)
    }
}

fn binary(op: BinOp, a: Expr, b: Expr) -> Expr {
    Expr::Binary(ExprBinary {
        attrs: Vec::new(),
        left: Box::new(a),
        op,
        right: Box::new(b),
    })
}

/// The operator of an infix operation, from its text.
fn infix(op: &str) -> BinOp {
    match op.trim() {
        "+" => BinOp::Add(Default::default()),
        "-" => BinOp::Sub(Default::default()),
        "*" => BinOp::Mul(Default::default()),
        "/" => BinOp::Div(Default::default()),
        op => unreachable!("no syntax for the operator {op:?}"),
    }
}

fn method(receiver: Expr, name: &str, args: Vec<Expr>) -> Expr {
    Expr::MethodCall(ExprMethodCall {
        attrs: Vec::new(),
        receiver: Box::new(receiver),
        dot_token: Default::default(),
        method: ident(name),
        turbofish: None,
        paren_token: Default::default(),
        args: Punctuated::from_iter(args),
    })
}

/// `a <op> 0.0`.
fn compare(op: BinOp, a: Expr) -> Expr {
    binary(op, a, float(0.0, ""))
}

/// A block of one expression.
fn block(e: Expr) -> Block {
    Block {
        brace_token: Default::default(),
        stmts: vec![Stmt::Expr(e, None)],
    }
}

/// `if cond { a } else <b>`, `b` a block or another `if`.
fn if_else(cond: Expr, a: Expr, b: Expr) -> Expr {
    let b = match b {
        b @ Expr::If(_) => b,
        b => Expr::Block(ExprBlock {
            attrs: Vec::new(),
            label: None,
            block: block(b),
        }),
    };
    Expr::If(ExprIf {
        attrs: Vec::new(),
        if_token: Default::default(),
        cond: Box::new(cond),
        then_branch: block(a),
        else_branch: Some((Default::default(), Box::new(b))),
    })
}

/// `let <name> = value;`.
fn local(name: Ident, value: Expr) -> Stmt {
    Stmt::Local(Local {
        attrs: Vec::new(),
        let_token: Default::default(),
        modifiers: Default::default(),
        pat: Pat::Ident(PatIdent {
            attrs: Vec::new(),
            by_ref: None,
            mutability: None,
            ident: name,
            subpat: None,
        }),
        init: Some(LocalInit {
            eq_token: Default::default(),
            expr: Box::new(value),
            diverge: None,
        }),
        semi_token: Default::default(),
    })
}

/// `place = value;`.
fn assign(place: Expr, value: Expr) -> Stmt {
    Stmt::Expr(
        Expr::Assign(ExprAssign {
            attrs: Vec::new(),
            left: Box::new(place),
            eq_token: Default::default(),
            right: Box::new(value),
        }),
        Some(Default::default()),
    )
}

/// The trees of [`Render`]'s text.
impl Render<'_> {
    /// [`Render::expr`]: `o` with at least binding strength `min`.
    fn tree(&self, o: Operand, min: Prec) -> Expr {
        let e = match o {
            Operand::Slot(k) => match self.names[k as usize] {
                Name::Inline => self.instr_tree(&self.instrs[k as usize]),
                name => path(name_ident(name)),
            },
            Operand::Const(v) => number(v, ""),
            Operand::Param(k) => Expr::Field(ExprField {
                attrs: Vec::new(),
                base: Box::new(path(ident("p"))),
                dot_token: Default::default(),
                member: Member::Named(ident(&self.params[k as usize])),
            }),
            Operand::Pre(k) => element("c", k),
            Operand::Coord(i) => element("q", i),
            Operand::Rate(i) => element("qd", i),
            Operand::Time => path(ident("t")),
        };
        if self.prec(o) < min {
            paren(e)
        } else {
            e
        }
    }

    /// The receiver of a method call (see [`Render::instr`]).
    fn receiver_tree(&self, a: Operand) -> Expr {
        match a {
            Operand::Const(v) if v.is_finite() => {
                let e = number(v, "_f64");
                if v < 0.0 {
                    paren(e)
                } else {
                    e
                }
            }
            _ => self.tree(a, Prec::Atom),
        }
    }

    /// [`Render::block_expr`]: the value of a block.
    fn block_tree(&self, o: Operand) -> Expr {
        let e = self.tree(o, Prec::Sum);
        if self.block_needs_parens(o) {
            paren(e)
        } else {
            e
        }
    }

    /// [`Render::instr`]: one instruction.
    fn instr_tree(&self, ins: &Instr) -> Expr {
        let [a, b, c] = ins.args;
        match ins.op.syntax() {
            Syntax::Infix(op, left, right) => {
                binary(infix(op), self.tree(a, left), self.tree(b, right))
            }
            Syntax::Neg => neg(self.tree(a, Prec::Unary)),
            Syntax::Method(name) => method(self.receiver_tree(a), name, Vec::new()),
            Syntax::Method2(name) => {
                method(self.receiver_tree(a), name, vec![self.tree(b, Prec::Sum)])
            }
            Syntax::Powi(n) => method(self.receiver_tree(a), "powi", vec![int(n as usize)]),
            Syntax::Sign => if_else(
                compare(BinOp::Gt(Default::default()), self.tree(a, Prec::Atom)),
                float(1.0, ""),
                if_else(
                    compare(BinOp::Lt(Default::default()), self.tree(a, Prec::Atom)),
                    neg(float(1.0, "")),
                    float(0.0, ""),
                ),
            ),
            Syntax::Select => if_else(
                compare(BinOp::Gt(Default::default()), self.tree(a, Prec::Sum)),
                self.block_tree(b),
                self.block_tree(c),
            ),
        }
    }
}

/// The tree of statement `k` of `tape`, as [`super::render::statement`]
/// writes it.
fn statement_tree(r: &Render<'_>, tape: &Tape, k: usize, stores: &dyn Stores) -> Stmt {
    let st = &tape.stmts[k];
    match (st.bind, st.value) {
        (Bind::Let(id), Operand::Slot(v)) => local(
            name_ident(Name::Node(id)),
            r.instr_tree(&tape.instrs[v as usize]),
        ),
        (Bind::Part(id, j), Operand::Slot(v)) => local(
            name_ident(Name::Part(id, j)),
            r.instr_tree(&tape.instrs[v as usize]),
        ),
        (Bind::Let(id), o) => local(name_ident(Name::Node(id)), r.tree(o, Prec::Sum)),
        (Bind::Part(id, j), o) => local(name_ident(Name::Part(id, j)), r.tree(o, Prec::Sum)),
        (Bind::Store(j), o) => match stores.place(j as usize) {
            Some((array, i, second)) => {
                let mut place = index(path(ident(array)), i);
                if let Some(i2) = second {
                    place = index(place, i2);
                }
                assign(place, r.tree(o, Prec::Sum))
            }
            None => Stmt::Expr(r.block_tree(o), None),
        },
    }
}

/// Statement `k` of `tape` as prettyplease lays it out at `indent` (4 in
/// a function of the file, 8 in a function of a module), appended to
/// `out`.
pub(crate) fn statement(
    r: &Render<'_>,
    tape: &Tape,
    k: usize,
    stores: &dyn Stores,
    indent: usize,
    out: &mut String,
) {
    // The statement in a function, in as many modules as the indentation
    // takes; laid out, and the wrapper's lines cut off again.
    let depth = (indent / 4).max(1);
    let mut f: ItemFn = syn::parse_quote!(
        fn f() {}
    );
    f.block.stmts.push(statement_tree(r, tape, k, stores));
    let mut item = Item::Fn(f);
    for _ in 1..depth {
        let mut m: ItemMod = syn::parse_quote!(
            mod m {}
        );
        if let Some((_, content)) = &mut m.content {
            content.push(item);
        }
        item = Item::Mod(m);
    }
    let text = prettyplease::unparse(&File {
        shebang: None,
        frontmatter: None,
        attrs: Vec::new(),
        items: vec![item],
    });
    let lines: Vec<&str> = text.split_inclusive('\n').collect();
    assert!(
        lines.len() > 2 * depth,
        "prettyplease dropped the wrapper of a statement: {text}"
    );
    for line in &lines[depth..lines.len() - depth] {
        out.push_str(line);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cas::{Cas, Func, Id, SymKind};
    use crate::emit::cse::{self, Context, Sharing, NONE};

    /// Stores into `out[k]`, or returns the one value (`tail`).
    struct Out {
        tail: bool,
    }

    impl Stores for Out {
        fn place(&self, k: usize) -> Option<super::super::render::Place> {
            (!self.tail).then_some(("out", k, None))
        }
        fn tail(&self) -> bool {
            self.tail
        }
    }

    /// What prettyplease makes of one line of text at `indent`: the same
    /// wrapper as [`statement`], from text.
    fn formatted(line: &str, indent: usize) -> String {
        let depth = indent / 4;
        let text = format!(
            "{}fn f() {{\n{line}\n}}\n{}",
            "mod m {\n".repeat(depth - 1),
            "}\n".repeat(depth - 1)
        );
        let file = syn::parse_file(&text).expect("the line parses");
        let out = prettyplease::unparse(&file);
        let lines: Vec<&str> = out.split_inclusive('\n').collect();
        lines[depth..lines.len() - depth].concat()
    }

    /// Every kind of operation and operand, in expressions short and long
    /// (parameter names of 30 letters), written as one line of text and
    /// formatted, and as the tree made here: the same text.
    #[test]
    fn the_trees_are_those_of_the_text() {
        let mut cas = Cas::new();
        let names = [
            "a",
            "b",
            "a_parameter_with_a_long_name_x",
            "another_long_parameter_name_y",
        ];
        let ps: Vec<Id> = names
            .iter()
            .map(|n| {
                let s = cas.symbol(n, SymKind::Param);
                cas.sym(s)
            })
            .collect();
        let [a, b, la, lb] = [ps[0], ps[1], ps[2], ps[3]];
        let q: Vec<Id> = (0..3)
            .map(|i| {
                let s = cas.symbol(&format!("q{i}"), SymKind::Coord(i));
                cas.sym(s)
            })
            .collect();
        let t = {
            let s = cas.symbol("t", SymKind::Time);
            cas.sym(s)
        };
        // (Made before `qd0`, so that it comes first in their sum.)
        let sel2 = cas.if_pos(t, lb, q[2]);
        let qd0 = {
            let s = cas.symbol("qd0", SymKind::Rate(0));
            cas.sym(s)
        };
        let (m2, half, three, zero) = (cas.num(-2.0), cas.num(0.5), cas.num(3.0), cas.num(0.0));
        let big = cas.num(1e300);
        let mut roots = Vec::new();
        // Sums and differences, a negative first term, a quotient.
        let aq = cas.mul(a, q[0]);
        let d = cas.sub(q[1], aq);
        let n = cas.neg(q[2]);
        let x = cas.product(&[m2, la, q[1]]);
        let s1 = cas.sum(&[x, d, n]);
        roots.push(cas.div(s1, lb));
        // Powers, functions, a literal receiver, min and max, atan2.
        let p3 = cas.powi(q[0], 3);
        let sq = cas.sqrt(d);
        let pf = cas.pow(q[1], half);
        let pv = cas.pow(q[2], a);
        let sn = cas.sin(p3);
        let e = cas.func(Func::Exp, sq);
        let mx = cas.max(zero, pf);
        let mn = cas.min(m2, pv);
        let at = cas.atan2(sn, e);
        let s2 = cas.sum(&[mx, mn, at, big]);
        roots.push(cas.mul(s2, la));
        // Signs and selections, in the branches of one another and opening
        // a sum.
        let sg = cas.func(Func::Sign, d);
        let sel = cas.if_pos(t, q[0], lb);
        let inner = cas.add(sel2, qd0);
        let outer = cas.if_pos(q[1], inner, three);
        let ab = cas.func(Func::Abs, outer);
        roots.push(cas.sum(&[sel, sg, ab]));
        let ssel = cas.sin(sel);
        roots.push(cas.add(ssel, b));
        // A long sum of long products: statements wider than a line.
        let terms: Vec<Id> = (0..12)
            .map(|k| {
                let c = cas.num(k as f64 + 1.5);
                cas.product(&[c, la, lb, q[k % 3]])
            })
            .collect();
        roots.push(cas.sum(&terms));

        let mut param_index = vec![NONE; 16];
        for (k, n) in names.iter().enumerate() {
            param_index[cas.lookup_symbol(n).expect("a symbol").0 as usize] = k as u32;
        }
        let params: Vec<String> = names.iter().map(|n| n.to_string()).collect();
        let sharing = Sharing::default();
        let cx = Context {
            cas: &cas,
            sharing: &sharing,
            param_index: &param_index,
        };
        let (mut long, mut all) = (0, String::new());
        for (tail, roots) in [(false, roots.clone()), (true, vec![roots[2]])] {
            let stores = Out { tail };
            let tape = cse::with_scratch(cas.len(), |sc| cse::build(cx, sc, &[], &roots));
            let names = super::super::render::names_of(&tape);
            let r = Render {
                instrs: &tape.instrs,
                names: &names,
                params: &params,
            };
            for indent in [4, 8] {
                for k in 0..tape.stmts.len() {
                    let mut line = String::new();
                    super::super::render::line(&r, &tape, k, &stores, &mut line);
                    let mut tree = String::new();
                    statement(&r, &tape, k, &stores, indent, &mut tree);
                    assert_eq!(tree, formatted(&line, indent), "statement {k}");
                    long += usize::from(tree.lines().count() > 1);
                    all.push_str(&tree);
                }
            }
        }
        assert!(long > 0, "no statement was broken over lines");
        // An `if` opening a branch, and one opening the returned value, in
        // parentheses.
        assert!(all.contains("{\n        (if t > 0.0 {"), "{all}");
        assert!(all.contains("\n    (if "), "{all}");
    }
}

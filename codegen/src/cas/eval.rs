//! The interpreter: numeric evaluation of expressions, node by node (a
//! product of all its factors, reciprocals included; a sum in the order of
//! its terms). The operations themselves are those of [`crate::tape::Op`].

use super::node::{Cas, Id, Node, Sym};
use crate::tape::{Op, Power};

/// Values of symbols during evaluation.
pub trait Env {
    /// Value of the symbol `s`.
    fn value(&self, s: Sym) -> f64;
}

impl<F: Fn(Sym) -> f64> Env for F {
    fn value(&self, s: Sym) -> f64 {
        self(s)
    }
}

/// Applies a node's operation to the values of its children.
fn apply(node: &Node, v: &[f64], env: &dyn Env) -> f64 {
    let at = |id: &Id| v[id.index()];
    match node {
        Node::Const(b) => f64::from_bits(*b),
        Node::Sym(s) => env.value(*s),
        Node::Add(ts) => ts.iter().map(at).sum(),
        Node::Mul(fs) => fs.iter().map(at).product(),
        // The power as the generated code computes a constant one.
        Node::Pow(b, e) => Power::eval(at(b), at(e)),
        Node::Func(f, a) => f.apply(at(a)),
        Node::Atan2(y, x) => Op::Atan2.eval(at(y), at(x), 0.0),
        Node::Min(a, b) => Op::Min.eval(at(a), at(b), 0.0),
        Node::Max(a, b) => Op::Max.eval(at(a), at(b), 0.0),
        Node::IfPos(c, a, b) => Op::Select.eval(at(c), at(a), at(b)),
    }
}

impl Cas {
    /// Evaluates several expressions at once, sharing common subexpressions.
    pub fn eval_many(&self, roots: &[Id], env: &dyn Env) -> Vec<f64> {
        let order = self.reachable(roots);
        let max = roots.iter().map(|r| r.index() + 1).max().unwrap_or(0);
        let mut v = vec![0.0; max];
        for id in order {
            v[id.index()] = apply(self.node(id), &v, env);
        }
        roots.iter().map(|r| v[r.index()]).collect()
    }

    /// Evaluates one expression.
    pub fn eval(&self, root: Id, env: &dyn Env) -> f64 {
        self.eval_many(&[root], env)[0]
    }
}

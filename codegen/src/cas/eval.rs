//! The interpreter: numeric evaluation of expressions.

use super::node::{Cas, Id, Node, Sym};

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
        Node::Pow(b, e) => {
            let (b, e) = (at(b), at(e));
            if e.fract() == 0.0 && e.abs() <= 64.0 {
                b.powi(e as i32)
            } else if e == 0.5 {
                b.sqrt()
            } else {
                b.powf(e)
            }
        }
        Node::Func(f, a) => f.apply(at(a)),
        Node::Atan2(y, x) => at(y).atan2(at(x)),
        Node::Min(a, b) => at(a).min(at(b)),
        Node::Max(a, b) => at(a).max(at(b)),
        Node::IfPos(c, a, b) => {
            if at(c) > 0.0 {
                at(a)
            } else {
                at(b)
            }
        }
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

//! Human- and machine-readable listings of the derived equations.
//!
//! The infix listing uses `^` for powers and the standard function names
//! (`sin`, `cos`, `sqrt`, `min`, `max`, `atan2`, `Piecewise`), one
//! `name = expression` per line, so that SymPy's `sympify` (or any other
//! tool) can read and check every expression. With common subexpressions
//! shared, each shared node is printed once as `x<id> = ...` before its
//! first use.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use crate::cas::{Cas, Id, Node};
use crate::lower::Lowered;

/// Output format of [`equations`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Plain infix, SymPy-parseable.
    Infix,
    /// LaTeX (`align*`-style lines).
    Latex,
}

/// The named expressions of one phase, in print order.
fn named_roots(low: &Lowered, phase: usize) -> Vec<(String, Id)> {
    let ph = &low.model.phases[phase];
    let eq = &ph.eq;
    let coords: Vec<&str> = low
        .model
        .info
        .coordinates
        .iter()
        .map(|c| c.name.as_str())
        .collect();
    let mut out = vec![
        ("T".to_string(), eq.kinetic),
        ("V".to_string(), eq.potential),
        ("R".to_string(), eq.dissipation),
    ];
    for (i, &q) in eq.forces.iter().enumerate() {
        out.push((format!("Q_{}", coords[i]), q));
    }
    let n = coords.len();
    for i in 0..n {
        for j in i..n {
            out.push((format!("A_{}_{}", coords[i], coords[j]), eq.mass[i][j]));
        }
    }
    for (i, &s) in eq.rhs.iter().enumerate() {
        out.push((format!("S_{}", coords[i]), s));
    }
    out
}

/// Lists T, V, R, Q, A (upper triangle) and S of every phase.
///
/// With `cse`, subexpressions used more than once are printed once as
/// `x<id> = ...` and referred to by name; without it every expression is
/// printed as a full tree (which can be long for large models).
pub fn equations(low: &Lowered, format: Format, cse: bool) -> String {
    let cas = &low.cas;
    let mut out = String::new();
    let coords: Vec<String> = low
        .model
        .info
        .coordinates
        .iter()
        .map(|c| c.name.clone())
        .collect();
    let comment = match format {
        Format::Infix => "#",
        Format::Latex => "%",
    };
    let _ = writeln!(
        out,
        "{comment} model `{}`: {}",
        low.model.info.name, low.model.info.description
    );
    let _ = writeln!(
        out,
        "{comment} coordinates q = ({}); rates are written <name>_dot; time is t",
        coords.join(", ")
    );
    let _ = writeln!(
        out,
        "{comment} equations: A(q) q'' = S(q, q', t), S = Q - dR/dq' - dV/dq + dT/dq - (d/dt dT/dq')|q''=0"
    );
    for (k, ph) in low.model.phases.iter().enumerate() {
        let frozen: Vec<&str> = ph.frozen.iter().map(|&i| coords[i].as_str()).collect();
        let _ = writeln!(out);
        let _ = writeln!(
            out,
            "{comment} phase `{}`{}",
            ph.name,
            if frozen.is_empty() {
                String::new()
            } else {
                format!(" (frozen: {})", frozen.join(", "))
            }
        );
        let roots = named_roots(low, k);
        match format {
            Format::Infix => {
                let bound = if cse {
                    shared(cas, &roots.iter().map(|r| r.1).collect::<Vec<_>>())
                } else {
                    BTreeMap::new()
                };
                // Shared nodes in id order: children before parents.
                for (&id, name) in &bound {
                    let _ = writeln!(out, "{name} = {}", cas.to_infix_with(id, &bound));
                }
                for (name, id) in &roots {
                    let _ = writeln!(out, "{name} = {}", cas.to_infix_with(*id, &bound));
                }
            }
            Format::Latex => {
                for (name, id) in &roots {
                    let (head, sub) = name.split_once('_').unwrap_or((name, ""));
                    let lhs = if sub.is_empty() {
                        head.to_string()
                    } else {
                        format!("{head}_{{{}}}", sub.replace('_', "\\_"))
                    };
                    let _ = writeln!(out, "{lhs} &= {} \\\\", cas.to_latex(*id));
                }
            }
        }
    }
    out
}

/// Non-leaf nodes used more than once among `roots`, named `x<id>`.
fn shared(cas: &Cas, roots: &[Id]) -> BTreeMap<Id, String> {
    let order = cas.reachable(roots);
    let mut uses: BTreeMap<Id, u32> = BTreeMap::new();
    for &id in &order {
        for c in cas.children(id) {
            *uses.entry(c).or_insert(0) += 1;
        }
    }
    for &r in roots {
        *uses.entry(r).or_insert(0) += 1;
    }
    order
        .into_iter()
        .filter(|id| !matches!(cas.node(*id), Node::Const(_) | Node::Sym(_)))
        .filter(|id| uses.get(id).copied().unwrap_or(0) >= 2)
        .map(|id| (id, format!("x{}", id.0)))
        .collect()
}

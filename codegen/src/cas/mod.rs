//! A small computer algebra system, made for Lagrangian mechanics.
//!
//! Expressions live in one arena ([`Cas`]) as a hash-consed DAG: every node
//! is stored once, and a node's children always have smaller ids than the
//! node itself. Structural sharing is therefore free, a walk in id order is a
//! topological order, and common subexpression elimination at emission is a
//! walk over ids.
//!
//! The constructors simplify as they build: sums and products are flattened
//! and n-ary with sorted children, constants fold, like terms and like
//! factors combine, integer powers of products distribute. There is no
//! expansion of products over sums: expressions stay factored, which keeps
//! them small.
//!
//! ```
//! use codegen::cas::{Cas, SymKind};
//! let mut cas = Cas::new();
//! let x = cas.symbol("x", SymKind::Param);
//! let xs = cas.sym(x);
//! let two = cas.num(2.0);
//! let sq = cas.pow(xs, two);
//! let s = cas.sin(sq);
//! let d = cas.diff(s, x); // 2 x cos(x^2)
//! assert_eq!(cas.to_infix(d), "2*x*cos(x^2)");
//! ```

mod diff;
mod eval;
mod node;
mod print;
mod series;

pub use eval::Env;
pub use node::{Cas, Func, Id, Node, Sym, SymKind};
pub use series::SeriesError;
